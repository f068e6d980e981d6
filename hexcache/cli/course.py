"""``hexcache experiment --scenario course``: the course protocol
(:mod:`hexsim.experiment.run.course`) from the experiment command's options."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import typer

from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot

COURSE = "course"
"""The ``--scenario`` name of the course protocol."""
QUICK_PLAIN_S = 20.0
"""--quick: each plain walk of the course [s]."""


def run_course(config_path: Path, artefact: Path | None, out: Path, config: HexstabConfig,
               robot: Robot, *, legs: tuple[str, ...], trials: int | None,
               conditions: tuple[str, ...], jobs: int, quick: bool, plain_walk: float | None,
               stream: str, seed: int | None, progress: Callable[..., None]) -> list[Path]:
    """Run the course protocol into ``out``: slips on every leg (``legs``), of every class,
    on the plate and ice, 3 per class and event (--quick: the plate only, 1 slip per class,
    20 s plain walks); the files written."""
    from hexsim.experiment import CourseProtocol, run_course_experiment, world_from_config

    world = world_from_config(config)
    walk_s = plain_walk or (QUICK_PLAIN_S if quick else world.timing.plain_walk_s)
    events = ("plate",) if quick else ("plate", "ice")
    protocol = CourseProtocol(legs=legs or robot.model.leg_names,
                              events=tuple(world.scenario(e) for e in events),
                              trials=trials or (1 if quick else 3), conditions=conditions,
                              jobs=jobs,
                              timing=replace(world.timing, plain_walk_s=walk_s),
                              stream=stream, seed=1 if seed is None else seed)  # type: ignore[arg-type]
    result, files = run_course_experiment(config_path, artefact, out, protocol,
                                          progress=progress)
    typer.echo(f"course: {len(result.outcomes)} runs in {result.wall_s:.0f} s -> "
               f"{files['tables']} (summary.json, runs.csv, plain.csv)")
    return list(files.values())
