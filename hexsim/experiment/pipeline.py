"""The whole experiment behind ``hexcache experiment``: set up, run the protocol (one
scenario, the library, or the randomised protocol), write the report and the traces, and
render the frame strips of the recorded runs; or the course protocol and its report."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.errors import SimulationError
from hexrun.model.robot import build_robot
from hexsim.experiment.report.course import write_course_report
from hexsim.experiment.report.files import write_report, write_traces
from hexsim.experiment.report.library import write_library, write_randomised
from hexsim.experiment.report.render import frame_strip
from hexsim.experiment.run.course import CourseProtocol, CourseResult, run_course_protocol
from hexsim.experiment.run.protocol import (
    ExperimentResult,
    MapRuns,
    Outcome,
    Protocol,
    make_setup,
    run_protocol,
    setup_for,
)
from hexsim.experiment.run.randomised import (
    Randomised,
    RandomisedResult,
    randomised_setups,
    run_randomised,
)
from hexsim.experiment.settings import world_from_config


def run_experiment(config_path: str | Path, artefact_path: str | Path | None, out: Path,
                   protocol: Protocol, *,
                   progress: Callable[[int, int, Outcome], None] | None = None,
                   bag_format: str | None = None, map_runs: MapRuns | None = None
                   ) -> tuple[ExperimentResult, dict[str, Path], list[str]]:
    """The whole experiment: set up, run the protocol (locally, or through ``map_runs``: a
    cluster), write the report, traces and frames; with ``bag_format`` (rosbag1, sqlite3,
    mcap) each run's sensor streams as a bag in ``out/bags/``.

    Returns:
        The result, the files written (name -> path) and notes (e.g. why frames were skipped).
    """
    setup = make_setup(config_path, artefact_path, protocol.scenario, protocol.timing)
    bags = (out / "bags", bag_format) if bag_format is not None else None
    result = run_protocol(setup, protocol, progress=progress, bags=bags, map_runs=map_runs)
    files = write_report(result, out)
    files["traces"] = write_traces(result, out / "traces.npz")
    notes: list[str] = []
    tm = protocol.timing
    for label, frames in sorted(result.frames.items()):
        outcome = next(o for o in result.outcomes if o.trial.label == label)
        trial = outcome.trial
        t_onset = outcome.row["t_onset_s"] + tm.stand_s
        name = f"frames_{trial.leg}_{trial.condition}"
        try:
            files[name] = frame_strip(
                setup, setup.event_for(trial).terrain, frames, out / f"{name}.png",
                t_from=t_onset - 0.2, t_to=t_onset + tm.window_s, count=8,
                title=f"{protocol.scenario.name}: leg {trial.leg}, condition "
                      f"{trial.condition} (t from {protocol.scenario.onset})")
        except SimulationError as exc:
            notes.append(f"frames skipped: {exc}")
            break
    return result, files, notes


def run_library(config_path: str | Path, artefact_path: str | Path | None, out: Path,
                protocols: list[Protocol], *,
                progress: Callable[[int, int, Outcome], None] | None = None,
                bag_format: str | None = None, map_runs: MapRuns | None = None
                ) -> Iterator[tuple[ExperimentResult, dict[str, Path], list[str]]]:
    """:func:`run_experiment` for each protocol (one per scenario), yielding as each ends:
    one scenario writes into ``out``, several into ``out/NAME`` with ``out/library.md``
    summing them up (:func:`~hexsim.experiment.report.library.write_library`)."""
    if len(protocols) == 1:
        yield run_experiment(config_path, artefact_path, out, protocols[0], progress=progress,
                             bag_format=bag_format, map_runs=map_runs)
        return
    results = []
    for protocol in protocols:
        done = run_experiment(config_path, artefact_path, out / protocol.scenario.name,
                              protocol, progress=progress, bag_format=bag_format,
                              map_runs=map_runs)
        results.append(done[0])
        yield done
    write_library(results, out / "library.md")


def run_randomised_experiment(config_path: str | Path, artefact_path: str | Path | None,
                              out: Path, protocol: Randomised, *,
                              progress: Callable[[int, int, Outcome], None] | None = None
                              ) -> tuple[RandomisedResult, dict[str, Path]]:
    """The randomised protocol behind ``hexcache experiment --randomised N``: a setup per
    scenario drawn from, the runs, and its report in ``out``."""
    config = load_config(config_path)
    cache = load(artefact_path) if artefact_path is not None else None
    base = setup_for(config, build_robot(config), cache)
    setups = randomised_setups(base, world_from_config(config), protocol)
    result = run_randomised(setups, protocol, progress=progress)
    return result, write_randomised(result, out)


def run_course_experiment(config_path: str | Path, artefact_path: str | Path | None,
                          out: Path, protocol: CourseProtocol, *,
                          progress: Callable[[int, int, Outcome], None] | None = None,
                          map_runs: MapRuns | None = None
                          ) -> tuple[CourseResult, dict[str, Path]]:
    """The course protocol behind ``hexcache experiment --scenario course``
    (:mod:`hexsim.experiment.run.course`) and its report in ``out``."""
    setup = make_setup(config_path, artefact_path, protocol.events[0], protocol.timing)
    result = run_course_protocol(setup, protocol, progress=progress, map_runs=map_runs)
    return result, write_course_report(result, out)
