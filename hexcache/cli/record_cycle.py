"""``hexcache record-cycle``: the gait cycle (generated from the config, or the steady cycle
a bag walks), checked to stay in M_stable, written as a cycle file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache.bags.reader import DEFAULT_JOINT_TOPIC
from hexcache.build.cycle_file import write_cycle
from hexcache.cli.base import ConfigArg, config_and_robot, reported
from hexcache.output import prepare_file
from hexgait import TripodGait
from hexrun.cycle import MIN_SAMPLES, check_cycle_stable


def record_cycle(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Cycle file to write (CSV).",
                                      show_default=False)],
    samples: Annotated[int | None, typer.Option(
        min=MIN_SAMPLES, help="Samples per cycle (default: the config's gait.samples).")] = None,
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
        prepare_file(out)
        n = samples or config.gait.samples
        where = ""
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
