"""The ``hexcache`` command line: thin commands over library functions.

Each command parses its arguments, loads the config, calls the library and prints one
result line. Project errors (:class:`~hexrun.errors.HexstabError`) become one line on
stderr and exit code 1; add a command by writing a function under ``with _reported():``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from hexcache import __version__
from hexcache.bags.reader import DEFAULT_IMU_TOPIC, DEFAULT_JOINT_TOPIC, DEFAULT_PATH_DONE_TOPIC
from hexcache.build import build_cache, interrupt_on_signals
from hexcache.cycle_file import write_cycle
from hexcache.forest import terminal_progress
from hexcache.output import prepare_file, prepare_folder
from hexcache.progress import terminal_messages
from hexgait import TripodGait
from hexrun.config import MODES, HexstabConfig, load_config
from hexrun.cycle import MIN_SAMPLES, check_cycle_stable
from hexrun.errors import ConfigError, HexstabError
from hexrun.model.robot import Robot, build_robot
from hexrun.ros.messages import IMU_FRAMES

app = typer.Typer(
    name="hexcache",
    help="Offline tools of hexstab: record gait cycles, build and inspect the stable cache.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

ConfigArg = Annotated[Path, typer.Argument(
    metavar="CONFIG", show_default=False,
    help="TOML config file, e.g. configs/phantomx_tripod.toml.")]


def _file_id(path: Path | None) -> tuple[int, int, int] | None:
    """What identifies the file at ``path`` (device, inode, modification time), or None."""
    try:
        st = path.stat() if path is not None else None
    except OSError:
        return None
    return None if st is None else (st.st_dev, st.st_ino, st.st_mtime_ns)


@contextmanager
def _reported(output: Path | None = None) -> Iterator[None]:
    """Turn a project error into one line on stderr and exit code 1, an interrupt into one
    line and exit code 130 that says whether ``output`` was written (it was if the file there
    is another one than before: the writer replaces it atomically)."""
    before = _file_id(output)
    try:
        yield
    except HexstabError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=1) from None
    except KeyboardInterrupt:
        written = output is not None and _file_id(output) not in (before, None)
        typer.echo(f"interrupted after {output} was written (it is complete)" if written
                   else "interrupted: nothing was written", err=True)
        raise typer.Exit(code=130) from None
    except ModuleNotFoundError as exc:  # an optional extra that is not installed
        package = (exc.name or "").split(".")[0]
        extra = _EXTRAS.get(package)
        hint = f": pip install -e '.[{extra}]'" if extra else ""
        typer.echo(f"error: this command needs the Python package {package or exc}{hint}",
                   err=True)
        raise typer.Exit(code=1) from None


_EXTRAS = {"mujoco": "sim", "matplotlib": "plot", "rosbags": "ros"}
"""Optional packages and the extra that installs each."""


def _load(config_path: Path) -> tuple[HexstabConfig, Robot]:
    config = load_config(config_path)
    return config, build_robot(config)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hexcache {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Offline tools of hexstab: record gait cycles, build and inspect the stable cache."""


@app.command("record-cycle")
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
    with _reported():
        config, robot = _load(config_path)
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


@app.command("build")
def build(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Artefact to write (HDF5).",
                                      show_default=False)],
    cycle: Annotated[Path | None, typer.Option(
        help="Cycle file (hexstab-cycle CSV); default: the config's generated gait.")] = None,
    seeds: Annotated[int | None, typer.Option(min=1, help="Trees (default: build.seeds).")] = None,
    nodes_per_tree: Annotated[int | None, typer.Option(
        min=1, help="Nodes per tree (default: build.nodes_per_tree).")] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="Master seed (default: build.seed).")]
    = None,
    jobs: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")]
    = None,
    mode: Annotated[str | None, typer.Option(
        help="Constraints defining M_stable: tips, orientation or both (default: the config's).")]
    = None,
    scheduler: Annotated[str | None, typer.Option(
        metavar="ADDRESS", help="Grow the trees on this Dask cluster (e.g. tcp://host:8786; "
        "docs/cluster.md) instead of local processes; same artefact.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Grow the RRT forest inside M_stable around the gait cycle and write the cache artefact."""
    with _reported(out), interrupt_on_signals():  # SIGTERM too, up to the last line
        config = load_config(config_path)
        report = build_cache(config, out, cycle_path=cycle, seeds=seeds,
                             nodes_per_tree=nodes_per_tree, seed=seed, jobs=jobs, mode=mode,
                             progress=None if quiet else terminal_progress(),
                             notice=lambda line: typer.echo(line, err=True),
                             scheduler=scheduler)
        typer.echo(
            f"built {report.n_points:,} points in {report.n_trees} trees in "
            f"{report.total_seconds:.1f} s ({report.nodes_per_second:,.0f} nodes/s) -> "
            f"{report.path} ({report.file_bytes / 1e6:.1f} MB)")


@app.command("inspect")
def inspect(
    artefact: Annotated[Path, typer.Argument(metavar="FILE", help="Cache artefact (HDF5).",
                                             show_default=False)],
    verify: Annotated[bool, typer.Option(
        "--verify", help="Re-check every point, the forest, the edges and the index.")] = False,
    plot: Annotated[Path | None, typer.Option(
        metavar="OUT.png", help="Write a picture of the cloud and the tip clouds.")] = None,
) -> None:
    """Summarise an artefact; with --verify exit 1 and print one line per problem found."""
    from hexcache import inspect as inspection
    from hexrun.artefact.reader import load

    with _reported():
        if plot is not None:
            prepare_file(plot)
        cache = load(artefact)
        typer.echo(inspection.format_summary(inspection.summarise(cache)))
        problems = inspection.verify(artefact) if verify else []
        for line in problems:
            typer.echo(line, err=True)
        if verify and not problems:
            rule = "every resting facet" if cache.cmap.every_facet else "the least tilted facet"
            typer.echo(f"verify: OK (points in M_stable on {rule}, forest rooted at the seeds, "
                       "edges valid, checksums, index = brute force)")
        if plot is not None:
            typer.echo(f"plot -> {inspection.plot(cache, plot)}")
        if problems:
            raise typer.Exit(code=1)


@app.command("replay")
def replay(
    config_path: ConfigArg,
    artefact: Annotated[Path, typer.Option(metavar="FILE", help="Cache artefact (HDF5).",
                                           show_default=False)],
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
    imu_frame: Annotated[str, typer.Option(
        help="flu: REP-103 (x forward, y left, z up); frd: an NED/FRD AHRS.")] = "flu",
    ignore_extra_joints: Annotated[bool, typer.Option(
        "--ignore-extra-joints", help="Ignore joints the robot model does not have.")] = False,
    mode: Annotated[str | None, typer.Option(
        help="tips, orientation or both (default: the config's runtime.mode).")] = None,
    seed: Annotated[int | None, typer.Option(
        min=0, help="The stabiliser's seed (default: the config's runtime.seed).")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Replay a bag's joint and IMU streams through hexrun's stabiliser, as on the robot."""
    from dataclasses import replace as with_fields

    from hexcache.bags.replay import ReplayOptions, format_summary, replay_bag
    from hexrun.artefact.reader import load

    with _reported():
        config = load_config(config_path)
        runtime = config.runtime if mode is None else with_fields(
            config.runtime, mode=_choice("--mode", mode, MODES))
        runtime = runtime if seed is None else with_fields(runtime, seed=seed)
        imu_frame = _choice("--imu-frame", imu_frame, IMU_FRAMES)
        cache = load(artefact)
        report = replay_bag(cache, runtime, bag, out, ReplayOptions(
            joint_topic=joint_topic, imu_topic=imu_topic, path_done_topic=path_done_topic,
            imu_frame=imu_frame, allow_extra=ignore_extra_joints),
            progress=None if quiet else terminal_messages())
        typer.echo(format_summary(report.summary))
        typer.echo(f"  -> {', '.join(str(p) for p in report.files.values())}")


def _choice(option: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ConfigError(option, value, f"one of {', '.join(choices)}")
    return value


@app.command("experiment")
def experiment(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the CSV, tables and figures.",
                                      show_default=False)],
    artefact: Annotated[Path | None, typer.Option(
        metavar="FILE", help="Cache artefact (HDF5); needed for orientation, tips, both.")]
    = None,
    legs: Annotated[list[str] | None, typer.Option(
        help="Slipping legs (repeat or comma-separate; default: all).")] = None,
    trials: Annotated[int | None, typer.Option(min=1, help="Trials per leg and condition "
                                               "(default 3; 1 with --quick).")] = None,
    conditions: Annotated[list[str] | None, typer.Option(
        help="none, orientation, tips, both, pid (repeat or comma-separate; default: all).")]
    = None,
    jobs: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")]
    = None,
    quick: Annotated[bool, typer.Option(
        "--quick", help="A short run: a front leg of the first tripod and a rear leg of the "
                        "second, 1 trial, 20 s plain-floor walks.")] = False,
    scheduler: Annotated[str | None, typer.Option(
        metavar="ADDRESS", help="Run on this Dask cluster (e.g. tcp://host:8786; "
        "docs/cluster.md) instead of local processes.")] = None,
    bag: Annotated[str | None, typer.Option(
        metavar="FORMAT", help="Also write each run's sensor streams as a bag in OUT/bags/: "
                               "rosbag1, sqlite3 or mcap (needs the ros extra).")] = None,
    scenario: Annotated[list[str] | None, typer.Option(
        help="Scenarios of the library (plate, ice, hole, push, slope, or the config's "
             "[scenario.NAME]; repeat or comma-separate; default: plate). Several go to "
             "OUT/NAME/ with a summary in OUT/library.md.")] = None,
    randomised: Annotated[int | None, typer.Option(
        min=1, metavar="N", help="Instead: N slips drawn at random (scenario, leg, landing, "
                                 "friction, placement, sensor noise), each under every "
                                 "condition; from the --scenario list (default: all).")]
    = None,
    seed: Annotated[int, typer.Option(min=0, help="Seed of --randomised.")] = 0,
    plain_walk: Annotated[float | None, typer.Option(
        min=1.0, metavar="SECONDS", help="Each plain-floor walk's length (default: the "
                                         "config's plain_walk_s; 20 s with --quick).")] = None,
    compute_scale: Annotated[float | None, typer.Option(
        min=0.0, metavar="X", help="The controller's computing time x X (a robot computer; "
                                   "default: the config's [experiment] compute_scale).")]
    = None,
) -> None:
    """Run the paper's slip experiment in MuJoCo: tables 1-5 and figures 8-9 with ours beside."""
    import os
    import sys

    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen frames; before MuJoCo loads
    from dataclasses import replace

    def names(values: list[str] | None) -> tuple[str, ...]:
        return tuple(v.strip() for x in values or [] for v in x.split(",") if v.strip())

    def progress(done: int, total: int, outcome: object) -> None:
        r = outcome.row  # type: ignore[attr-defined]
        if "sigma_roll_deg" in r and "leg" in r:
            what = (f"sigma r/p {r['sigma_roll_deg']:.2f}/{r['sigma_pitch_deg']:.2f} deg, "
                    f"detections {r['detections']}, t_rec {r['t_rec_s']:.2f} s, "
                    f"topple {'yes' if r['toppled'] else 'no'}")
        else:
            what = f"{r['walk_s']:.0f} s plain floor, false detections {r['false_detections']}"
        label = outcome.trial.label  # type: ignore[attr-defined]
        typer.echo(f"[{done:3d}/{total}] {label:20s} {what}  ({r['wall_s']:.1f} s)", err=True)
        sys.stderr.flush()

    with _reported():
        from hexsim.control import CONDITIONS
        from hexsim.experiment import (
            KINDS,
            Protocol,
            Randomised,
            quick_legs,
            run_library,
            run_randomised_experiment,
            world_from_config,
        )
        from hexsim.io.bag import BAG_FORMATS

        config, robot = _load(config_path)
        if bag is not None:
            _choice("--bag", bag, BAG_FORMATS)
            import rosbags  # noqa: F401  (fail now, not after the runs)
        prepare_folder(out)
        leg_names = names(legs) or (quick_legs(robot, config.gait) if quick
                                    else config.robot.legs)
        world = world_from_config(config)
        map_runs = None
        if randomised is not None and compute_scale is not None:
            raise ConfigError("--compute-scale", compute_scale,
                              "no --randomised (set [experiment] compute_scale in the config)")
        if scheduler is not None:
            if randomised is not None:
                raise ConfigError("--scheduler", scheduler, "no --randomised (local runs only)")
            from hexcache.experiment_remote import runs_on_cluster

            map_runs = runs_on_cluster(scheduler)
        if randomised is not None:
            chosen = names(scenario) or KINDS
            for name in chosen:
                world.scenario(name)  # an unknown name: one line, before any run
            done = run_randomised_experiment(
                config_path, artefact, out, Randomised(
                    randomised, seed, chosen, names(conditions) or CONDITIONS,
                    jobs or os.cpu_count() or 1), progress=progress)
            typer.echo(f"randomised: {len(done[0].outcomes)} runs in {done[0].wall_s:.0f} s "
                       f"-> {done[1]['tables']}")
            return
        walk_s = plain_walk or (20.0 if quick else world.timing.plain_walk_s)
        timing = replace(world.timing, plain_walk_s=walk_s)
        if compute_scale is not None:
            timing = replace(timing, compute=replace(timing.compute, scale=compute_scale))
        protocols = [Protocol(legs=leg_names, trials=trials or (1 if quick else 3),
                              conditions=names(conditions) or CONDITIONS,
                              jobs=jobs or os.cpu_count() or 1,
                              scenario=world.scenario(name), timing=timing)
                     for name in names(scenario) or ("plate",)]
        for result, files, notes in run_library(config_path, artefact, out, protocols,
                                                progress=progress, bag_format=bag,
                                                map_runs=map_runs):
            for note in notes:
                typer.echo(note, err=True)
            others = ", ".join(sorted(p.name for k, p in files.items() if k != "tables"))
            typer.echo(f"{result.protocol.scenario.name}: {len(result.outcomes)} runs in "
                       f"{result.wall_s:.0f} s -> {files['tables']} ({others})")


if __name__ == "__main__":
    app()
