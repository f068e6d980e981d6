"""What a course run adds to its row (:mod:`hexsim.experiment.run.rows`): where on the course
it walked, whether its slip's surface was where the foot landed (from MuJoCo's contacts), and
its false detections with the gait and the course segment each happened in. A detection is
false when it lies outside every slip's window: in a plain course walk every detection, in a
slip run one before the onset (less the 50 ms of :func:`~hexsim.experiment.analysis.metrics.
is_early`) or after the window's end."""

from __future__ import annotations

import json
import math
from collections import Counter
from typing import Any

import numpy as np

from hexsim.control.executor import ExecutorMode
from hexsim.experiment.analysis.metrics import EARLY_DETECTION_S
from hexsim.experiment.run.runner import MODE_CODES, Episode, Setup
from hexsim.experiment.scenario.course_draws import plan_for

STANDING = "standing"
"""The segment name of a detection before the walk starts."""


def course_columns(setup: Setup, ep: Episode) -> dict[str, Any]:
    """The course columns of ``ep``'s row (module docstring); ``false_where`` and, for a
    plain walk, ``walked_where`` (the seconds the gait walked, pauses left out) are JSON
    objects keyed ``gait/segment``; ``course_reached_s`` is how far along the course the run
    got [s] and ``gave_up`` its terminal decisions (after one the robot holds: the walk
    ends there)."""
    course = setup.course
    assert course is not None
    tr = ep.trial
    t0 = float(tr.course_from_s or 0.0)
    gaits = setup.config.walk.gaits
    where = [_where(setup, ep, float(e["t"]), t0) for e in ep.events
             if e["event"] == "detected" and _false(ep, float(e["t"]), setup.timing.window_s)]
    reached = float(ep.tick_course[:, 0].max()) if len(ep.tick_course) else 0.0
    out: dict[str, Any] = {"course_from_s": t0, "false_detections": len(where),
                           "false_where": json.dumps(dict(sorted(Counter(where).items()))),
                           "course_reached_s": t0 + reached,
                           "gave_up": sum(1 for e in ep.events if e["event"] == "gave_up")}
    if tr.leg is None:
        walked: Counter[str] = Counter()
        dt = np.diff(ep.tick_t, append=ep.tick_t[-1]) if len(ep.tick_t) else np.zeros(0)
        walking = (ep.tick_mode == MODE_CODES[ExecutorMode.WALK]) & (ep.tick_t >= ep.t_walk)
        for (tc, g), d, w in zip(ep.tick_course, dt, walking, strict=True):
            if w:
                seg = course.segments[course.segment_at(t0 + tc)].name
                walked[f"{gaits[int(g)]}/{seg}"] += float(d)
        out["walked_where"] = json.dumps({k: round(v, 3) for k, v in sorted(walked.items())})
        return out
    i = setup.robot.model.leg_names.index(tr.leg)
    plan = plan_for(course, t0)
    n = int(tr.touchdown or 0)
    t_land = t0 + float(plan.times[i, n])
    out.update({"segment": course.segments[course.segment_at(t_land)].name,
                "gait": str(plan.gait[i, n]), "course_t_land_s": t_land,
                **_landed(ep, setup.scale.foot_radius if setup.scale else 0.0)})
    return out


def _false(ep: Episode, t: float, window_s: float) -> bool:
    """Whether a detection at ``t`` [s] is outside the run's slip window (every detection
    of a plain walk is)."""
    if ep.trial.leg is None:
        return True
    if not math.isfinite(ep.t_onset):
        return True
    return t < ep.t_onset - EARLY_DETECTION_S or t > ep.t_onset + window_s


def _where(setup: Setup, ep: Episode, t: float, t0: float) -> str:
    """``gait/segment`` of the walk at time ``t`` [s] (the tick at or after it)."""
    course = setup.course
    assert course is not None
    if t < ep.t_walk or not len(ep.tick_course):
        return f"{setup.config.walk.gaits[0]}/{STANDING}"
    k = min(int(np.searchsorted(ep.tick_t, t)), len(ep.tick_t) - 1)
    tc, g = ep.tick_course[k]
    seg = course.segments[course.segment_at(t0 + float(tc))].name
    return f"{setup.config.walk.gaits[int(g)]}/{seg}"


def _landed(ep: Episode, radius: float) -> dict[str, Any]:
    """Whether the slip's foot truly landed on its own surface: its first contact with a
    plate (MuJoCo), the foot there within its plate grown by the foot's radius, and when."""
    plates = ep.event.terrain.plates
    hits = np.nonzero(ep.leg_on_plate)[0]
    if not len(hits) or not plates:
        return {"on_own_plate": 0, "t_contact_s": math.nan}
    k = int(hits[0])
    xy = ep.tips_xy[k]
    p = plates[0]
    inside = bool(np.all(np.abs(xy - np.asarray(p.centre)) <= np.asarray(p.size) / 2 + radius))
    return {"on_own_plate": int(inside), "t_contact_s": float(ep.tick_t[k] - ep.t_walk)}
