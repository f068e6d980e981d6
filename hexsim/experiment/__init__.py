"""The closed-loop slip experiment, by job: ``scenario`` (the event, the trials, where the
event lies, which legs are where), ``run`` (one episode, what a run returns, the protocols in
parallel processes), ``analysis`` (the metrics, the paper's numbers) and ``report`` (summary,
tables, figures, the output folder, frame strips); :mod:`.pipeline` is the whole experiment
behind ``hexcache experiment`` and :mod:`.settings` reads the world from the config. The
names below load their module on first use, so that reading a config (``.settings``) imports
no MuJoCo."""

from __future__ import annotations

import importlib
from typing import Any

_HOME = {
    "run_experiment": "pipeline", "run_library": "pipeline",
    "run_randomised_experiment": "pipeline", "run_course_experiment": "pipeline",
    "CourseProtocol": "run.course",
    "load_result": "report.files", "write_report": "report.files",
    "ExperimentResult": "run.protocol", "Outcome": "run.protocol", "Protocol": "run.protocol",
    "make_setup": "run.protocol", "run_protocol": "run.protocol", "setup_for": "run.protocol",
    "Randomised": "run.randomised",
    "Episode": "run.runner", "Setup": "run.runner", "measure_footholds": "run.runner",
    "run_episode": "run.runner",
    "KINDS": "scenario.event", "Scenario": "scenario.event", "Timing": "scenario.event",
    "leg_positions": "scenario.legs", "quick_legs": "scenario.legs",
    "Trial": "scenario.trial",
    "World": "settings", "world_from_config": "settings",
}
__all__ = sorted(_HOME)

def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'hexsim.experiment' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"hexsim.experiment.{home}"), name)
    globals()[name] = value
    return value
