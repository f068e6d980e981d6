"""``hexcache replay``: a bag's joint and IMU streams through hexrun's stabiliser, as on the
robot (:func:`hexcache.bags.replay.replay_bag`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache import __version__
from hexcache.bags.reader import DEFAULT_IMU_TOPIC, DEFAULT_JOINT_TOPIC, DEFAULT_PATH_DONE_TOPIC
from hexcache.bags.replay import EVENTS, FIGURE, SUMMARY
from hexcache.cli.base import ConfigArg, from_config, reported
from hexcache.cli.usage import choices
from hexcache.output import check_output_folder, removed_on_failure, write_manifest
from hexcache.progress import terminal_messages
from hexrun.config import MODES, RuntimeConfig, load_config
from hexrun.ros.messages import IMU_FRAMES

Mode = choices("Mode", MODES)
ImuFrame = choices("ImuFrame", IMU_FRAMES)


def replay(
    config_path: ConfigArg,
    artefact: Annotated[Path, typer.Option(
        "--artefact", "--artifact", metavar="FILE", help="Cache artefact (HDF5; the option "
        "may be spelt either way).", show_default=False)],
    bag: Annotated[Path, typer.Option(
        metavar="BAG", help="ROS 1 .bag file, or rosbag2 folder (sqlite3 or MCAP).",
        show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for events.jsonl, "
                                      "summary.json and replay.png.", show_default=False)],
    joint_topic: Annotated[str, typer.Option(help="sensor_msgs/JointState topic.")]
    = DEFAULT_JOINT_TOPIC,
    imu_topic: Annotated[str, typer.Option(help="sensor_msgs/Imu topic.")] = DEFAULT_IMU_TOPIC,
    path_done_topic: Annotated[str, typer.Option(
        help="std_msgs/Header topic of the executor's path-done reports, used when the bag "
             "has it; otherwise a path counts as done after its planned duration.")]
    = DEFAULT_PATH_DONE_TOPIC,
    imu_frame: Annotated[ImuFrame, typer.Option(
        help="flu: REP-103 (x forward, y left, z up); frd: an NED/FRD AHRS.")] = "flu",
    ignore_extra_joints: Annotated[bool, typer.Option(
        "--ignore-extra-joints", help="Ignore joints the robot model does not have.")] = False,
    mode: Annotated[Mode | None, typer.Option(
        help=f"The stabiliser's constraints ({from_config(RuntimeConfig, 'mode', 'runtime')})."
    )] = None,
    seed: Annotated[int | None, typer.Option(
        min=0, help=f"The stabiliser's seed ({from_config(RuntimeConfig, 'seed', 'runtime')})."
    )] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Write into --out even if it holds another command's results.")]
    = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Replay a bag's joint and IMU streams through hexrun's stabiliser, as on the robot."""
    from dataclasses import replace as with_fields

    from hexcache.bags.replay import ReplayOptions, format_summary, replay_bag
    from hexrun.artefact.reader import load

    with reported():
        config = load_config(config_path)
        runtime = config.runtime if mode is None else with_fields(config.runtime,
                                                                  mode=mode.value)
        runtime = runtime if seed is None else with_fields(runtime, seed=seed)
        check_output_folder(out, "replay", (EVENTS, SUMMARY, FIGURE), signature=(EVENTS,),
                            inputs={"config": config_path, "artefact": artefact, "bag": bag,
                                    "URDF": Path(config.robot.urdf_path)}, force=force)
        cache = load(artefact)
        with removed_on_failure(out):
            report = replay_bag(cache, runtime, bag, out, ReplayOptions(
                joint_topic=joint_topic, imu_topic=imu_topic, path_done_topic=path_done_topic,
                imu_frame=ImuFrame(imu_frame).value, allow_extra=ignore_extra_joints),
                progress=None if quiet else terminal_messages())
            write_manifest(out, "replay", report.files.values(),
                           creator=f"hexcache {__version__}")
        typer.echo(format_summary(report.summary))
        typer.echo(f"  -> {', '.join(str(p) for p in report.files.values())}")
