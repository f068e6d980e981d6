"""``hexcache experiment``: the paper's slip experiment in MuJoCo (one scenario, the
library or the randomised protocol; :mod:`hexsim.experiment.pipeline`), locally or on a
Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from hexcache import __version__
from hexcache.cli.base import ConfigArg, config_and_robot, from_config, reported
from hexcache.cli.course import COURSE, run_course
from hexcache.cli.usage import choices
from hexcache.output import (
    check_output_folder,
    prepare_folder,
    removed_on_failure,
    write_manifest,
)
from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot
from hexsim.control import CONDITIONS, STABILISER_CONDITIONS
from hexsim.experiment.scenario import KINDS
from hexsim.experiment.scenario.draws import STREAMS
from hexsim.experiment.settings import COMPUTE_PARAMS, TIMING_PARAMS, World
from hexsim.io.bag import BAG_FORMATS

Condition = choices("Condition", CONDITIONS)
BagFormat = choices("BagFormat", BAG_FORMATS)
SeedStream = choices("SeedStream", STREAMS)
REPORTED = SeedStream(STREAMS[0])

WRITES = ("runs.csv", "plain.csv", "tables.md", "summary.json", "traces.npz", "library.md",
          "randomised.md", "distributions.json", "randomised.png", "course.md")
"""Files an experiment writes into its folder (besides figures, frames and bags)."""
SIGNATURE = ("runs.csv", "library.md")
"""Files only an experiment writes: a folder holding one is an experiment's."""


def experiment(
    config_path: ConfigArg,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Folder for the CSV, tables and figures (required, unless "
        "--severity alone).", show_default=False)] = None,
    artefact: Annotated[Path | None, typer.Option(
        "--artefact", "--artifact", metavar="FILE", help="Cache artefact (HDF5; either "
        "spelling); needed for the conditions "
                             f"{', '.join(STABILISER_CONDITIONS)}.")]
    = None,
    legs: Annotated[list[str] | None, typer.Option(
        help="Slipping legs (repeat or comma-separate; default: all).")] = None,
    trials: Annotated[int | None, typer.Option(min=1, help="Trials per leg and condition "
                                               "(default 3; 1 with --quick).")] = None,
    conditions: Annotated[list[Condition] | None, typer.Option(
        help="Conditions to run (repeat or comma-separate; default: all).")]
    = None,
    jobs: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")]
    = None,
    quick: Annotated[bool, typer.Option(
        "--quick", help="A short run: a front leg of the first tripod and a rear leg of the "
                        "second, 1 trial, 20 s plain-floor walks.")] = False,
    scheduler: Annotated[str | None, typer.Option(
        metavar="ADDRESS", help="Run on this Dask cluster (e.g. tcp://host:8786; "
        "docs/cluster.md) instead of local processes.")] = None,
    bag: Annotated[BagFormat | None, typer.Option(
        help="Also write each run's sensor streams as a bag in OUT/bags/ (needs the ros "
             "extra).")] = None,
    scenario: Annotated[list[str] | None, typer.Option(
        help=escape(f"Scenarios of the library ({', '.join(KINDS)}, or the config's "
                    "[scenario.NAME]; repeat or comma-separate; default: plate). Several go "
                    f"to OUT/NAME/ with a summary in OUT/library.md. '{COURSE}' (alone): "
                    "the robot walks a commanded course, slips in turns, sideways and in "
                    "the ripple and wave gaits (docs/experiments.md)."))] = None,
    randomised: Annotated[int | None, typer.Option(
        min=1, metavar="N", help="Instead: N slips drawn at random (scenario, leg, landing, "
                                 "friction, placement, sensor noise), each under every "
                                 "condition; from the --scenario list (default: all).")]
    = None,
    seed: Annotated[int | None, typer.Option(
        min=0, help="The protocol's seed within its stream (default: 1; 0 with "
                    "--randomised).")] = None,
    stream: Annotated[SeedStream, typer.Option(
        help="The seed stream the slips are drawn from: "
        "'reported' for results, 'tuning' for choosing parameters (never a reported slip; "
        "docs/experiments.md).")] = REPORTED,
    plain_walk: Annotated[float | None, typer.Option(
        min=1.0, metavar="SECONDS", help="Each plain-floor walk's length ("
        f"{from_config(TIMING_PARAMS, 'plain_walk_s', 'experiment')}; 20 s with --quick).")]
    = None,
    compute_scale: Annotated[float | None, typer.Option(
        min=0.0, metavar="X", help="The controller's computing time x X (a robot computer; "
        f"{from_config(COMPUTE_PARAMS, 'scale', 'experiment')}).")]
    = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Write into --out even if it holds another command's results.")]
    = False,
    severity: Annotated[bool, typer.Option(
        "--severity", help="First print what each scenario's event does to this robot "
        "without stabilisation (foot travel, peak tilt; condition none on --legs, default the "
        "--quick legs, x --trials, default 1, slips of the tuning stream; a few seconds per "
        "scenario); without --out only that.")] = False,
) -> None:
    """Run the paper's slip experiment in MuJoCo: tables 1-5 and figures 8-9 with ours beside."""
    import os
    import sys

    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen frames; before MuJoCo loads
    from dataclasses import replace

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

    bag = bag and bag.value
    stream = stream.value
    with reported():
        from hexsim.experiment import (
            Protocol,
            Randomised,
            quick_legs,
            run_library,
            run_randomised_experiment,
            world_from_config,
        )

        for option, given, other, other_given, why in (
                ("--compute-scale", compute_scale, "--randomised", randomised,
                 "set [experiment] compute_scale in the config instead"),
                ("--scheduler", scheduler, "--randomised", randomised,
                 "randomised runs are local"),
                ("--bag", bag, "--scheduler", scheduler, "bags come from local runs only")):
            if given is not None and other_given is not None:
                raise typer.BadParameter(f"not with {other} ({why})", param_hint=option)
        config, robot = config_and_robot(config_path)
        if bag is not None:
            import rosbags  # noqa: F401  (fail now, not after the runs)
        world = world_from_config(config)
        leg_names = tuple(legs or ()) or (quick_legs(robot, config.gait) if quick
                                          else config.robot.legs)
        chosen = tuple(c.value for c in conditions or ()) or CONDITIONS
        scenarios = tuple(scenario or ()) or (KINDS if randomised is not None else ("plate",))
        course = COURSE in scenarios
        for option, given in (("--scenario", len(scenarios) > 1), ("--randomised", randomised),
                              ("--bag", bag), ("--scheduler", scheduler)):
            if course and given:
                raise typer.BadParameter(f"not with --scenario {COURSE} (it runs alone, "
                                         "locally)", param_hint=option)
        _check_options(leg_names, robot.model.leg_names, scenarios,
                       (*world.scenarios, COURSE), chosen if out is not None else (),
                       artefact)  # --severity alone: none
        if severity:
            if course:
                raise typer.BadParameter(f"not with --scenario {COURSE}",
                                         param_hint="--severity")
            _print_severity(config, robot, world, scenarios, tuple(legs or ()) or
                            quick_legs(robot, config.gait), trials or 1, jobs)
            if out is None:
                return
        if out is None:
            raise typer.BadParameter("missing (or give --severity alone)", param_hint="--out")
        check_output_folder(out, "experiment", WRITES, signature=SIGNATURE, force=force,
                            inputs={"config": config_path, "artefact": artefact,
                                    "URDF": Path(config.robot.urdf_path)})
        map_runs = None
        if scheduler is not None:
            from hexcache.execute.experiment_tasks import runs_on_cluster

            map_runs = runs_on_cluster(scheduler)
        written: list[Path] = []
        with removed_on_failure(out):
            prepare_folder(out)
            if course:
                written = run_course(config_path, artefact, out, config, robot,
                                     legs=tuple(legs or ()), trials=trials, conditions=chosen,
                                     jobs=jobs or os.cpu_count() or 1, quick=quick,
                                     plain_walk=plain_walk, stream=stream, seed=seed,
                                     progress=progress)
                write_manifest(out, "experiment", written, creator=f"hexcache {__version__}")
                return
            if randomised is not None:
                done = run_randomised_experiment(
                    config_path, artefact, out, Randomised(
                        randomised, 0 if seed is None else seed, scenarios, chosen,
                        jobs or os.cpu_count() or 1, stream=stream),
                    progress=progress)
                written += done[1].values()
                write_manifest(out, "experiment", written, creator=f"hexcache {__version__}")
                typer.echo(f"randomised: {len(done[0].outcomes)} runs in {done[0].wall_s:.0f} s "
                           f"-> {done[1]['tables']}")
                return
            walk_s = plain_walk or (20.0 if quick else world.timing.plain_walk_s)
            timing = replace(world.timing, plain_walk_s=walk_s)
            if compute_scale is not None:
                timing = replace(timing, compute=replace(timing.compute, scale=compute_scale))
            protocols = [Protocol(legs=leg_names, trials=trials or (1 if quick else 3),
                                  conditions=chosen, jobs=jobs or os.cpu_count() or 1,
                                  scenario=world.scenario(name), timing=timing,
                                  stream=stream, seed=1 if seed is None else seed)
                         for name in scenarios]
            for result, files, notes in run_library(config_path, artefact, out, protocols,
                                                    progress=progress, bag_format=bag,
                                                    map_runs=map_runs):
                written += files.values()
                for note in notes:
                    typer.echo(note, err=True)
                others = ", ".join(sorted(p.name for k, p in files.items() if k != "tables"))
                typer.echo(f"{result.protocol.scenario.name}: {len(result.outcomes)} runs in "
                           f"{result.wall_s:.0f} s -> {files['tables']} ({others})")
            if len(protocols) > 1:
                written.append(out / "library.md")
            write_manifest(out, "experiment", written, creator=f"hexcache {__version__}")


def _print_severity(config: HexstabConfig, robot: Robot, world: World,
                    scenarios: tuple[str, ...], legs: tuple[str, ...], trials: int,
                    jobs: int | None) -> None:
    """``--severity``: the unstabilised event of each scenario on this robot, printed."""
    import os

    from hexsim.experiment.run.severity import (
        SEVERITY_STREAM,
        RobotLimits,
        measure_severity,
        severity_lines,
    )

    runs = f"{len(legs)} leg{'s' if len(legs) > 1 else ''} x {trials} " \
           f"trial{'s' if trials > 1 else ''}"
    typer.echo(f"severity without stabilisation (condition none, {runs} of the "
               f"{SEVERITY_STREAM} stream):")
    found = measure_severity(config, robot, [world.scenario(n) for n in scenarios], legs,
                             trials=trials, jobs=jobs or os.cpu_count() or 1,
                             timing=world.timing)
    for line in severity_lines(found, RobotLimits.of(config)):
        typer.echo(f"  {line}")


def _check_options(legs: tuple[str, ...], robot_legs: tuple[str, ...],
                   scenarios: tuple[str, ...], known: tuple[str, ...],
                   conditions: tuple[str, ...], artefact: Path | None) -> None:
    """The options that depend on the config, checked before anything is written.

    Raises:
        typer.BadParameter: naming the option, the value and the choices.
    """
    for option, values, allowed in (("--legs", legs, robot_legs),
                                    ("--scenario", scenarios, known)):
        bad = [v for v in values if v not in allowed]
        if bad:
            raise typer.BadParameter(f"{bad[0]!r} is not one of {', '.join(allowed)}",
                                     param_hint=option)
    needing = [c for c in conditions if c in STABILISER_CONDITIONS]
    if artefact is None and needing:
        raise typer.BadParameter(
            f"missing; the conditions {', '.join(needing)} need a cache artefact (hexcache "
            "build writes one), or choose --conditions without them", param_hint="--artefact")
