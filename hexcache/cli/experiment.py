"""``hexcache experiment``: the paper's slip experiment in MuJoCo (one scenario, the
library or the randomised protocol; :mod:`hexsim.experiment.pipeline`), locally or on a
Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache.cli.base import ConfigArg, choice, config_and_robot, reported
from hexcache.output import prepare_folder
from hexrun.errors import ConfigError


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

    with reported():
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

        config, robot = config_and_robot(config_path)
        if bag is not None:
            choice("--bag", bag, BAG_FORMATS)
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
            from hexcache.execute.experiment_tasks import runs_on_cluster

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
