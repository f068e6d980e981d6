"""``hexcache record-cycle``: the gait cycle (generated from the config, or the steady cycle
a bag walks), checked to stay in M_stable, written as a cycle file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache.bags.reader import DEFAULT_JOINT_TOPIC
from hexcache.build.cycle_file import is_cycle_file, write_cycle
from hexcache.cli.base import ConfigArg, config_and_robot, from_config, reported
from hexcache.output import check_output_file, prepare_file, removed_on_failure
from hexgait import TripodGait
from hexrun.config import GaitConfig
from hexrun.cycle import MIN_SAMPLES, check_cycle_stable


def record_cycle(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option(
        "--out", "-o", show_default=False,
        help="Cycle file to write (CSV); an existing file there must be a cycle file.")],
    samples: Annotated[int | None, typer.Option(
        min=MIN_SAMPLES,
        help=f"Samples per cycle ({from_config(GaitConfig, 'samples', 'gait')}).")] = None,
    from_bag: Annotated[Path | None, typer.Option(
        metavar="BAG", help="Take the steady cycle the robot walked in this bag (ROS 1 "
                            "or rosbag2) instead of the config's generated gait.")] = None,
    joint_topic: Annotated[str, typer.Option(
        help="sensor_msgs/JointState topic (with --from-bag).")] = DEFAULT_JOINT_TOPIC,
    ignore_extra_joints: Annotated[bool, typer.Option(
        "--ignore-extra-joints", help="Ignore joints the robot model does not have.")] = False,
) -> None:
    """Record the gait cycle (generated, or found in a bag), check it stays in M_stable,
    write it to a file."""
    with reported():
        config, robot = config_and_robot(config_path)
        check_output_file(out, {"config": config_path, "URDF": Path(config.robot.urdf_path),
                                "bag": from_bag}, kind="a cycle file", is_kind=is_cycle_file)
        n = samples or config.gait.samples
        where = ""
        with removed_on_failure(out.absolute().parent):
            prepare_file(out)
            if from_bag is None:
                cycle = TripodGait(robot, config.gait).cycle(n)
            else:
                from hexcache.bags.cycle import cycle_from_bag

                cycle, fit = cycle_from_bag(from_bag, robot.model, config.gait.tripods, n,
                                            joint_topic=joint_topic,
                                            allow_extra=ignore_extra_joints)
                where = (f" from {fit.cycles} steady cycles ({fit.t_end - fit.t_start:.1f} s, "
                         f"residual {fit.spread:.4f} rad rms) of {from_bag}")
            check_cycle_stable(robot.cmap, cycle)
            path = write_cycle(out, cycle)
        typer.echo(f"recorded {cycle.n_samples} samples, period {cycle.period:.6g} s{where} "
                   f"-> {path}")
