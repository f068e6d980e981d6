"""Whether a trial's event meets only the foot it is meant for: the placement rule a draw must
pass before it runs (docs/experiments.md, "Protocols").

From the measured plain-floor footholds and the gait's landing times: no foot may stand on
a plate, patch or hole when the walk starts, and none other than the event's own may land
on it at or before the intended landing (nor the event's foot at an earlier landing),
counting a foot as on it when its sphere overlaps it (the foot's radius added to the
area); and the intended foot must land inside its area by at least its radius. A push has
no area and always passes. A draw that fails is drawn again from its stream
(:func:`~hexsim.experiment.scenario.draws.redrawn`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hexgait import TripodGait
from hexsim.experiment.scenario.placement import Event
from hexsim.experiment.scenario.trial import Trial

CLEARANCE = 1e-3
"""How far a cut leaves the event from a foot's sphere [m] (1 mm: off it, not touching)."""


def _areas(event: Event) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, half edges) of the event's plates, patches or hole [m, world]."""
    t = event.terrain
    out = [(np.asarray(p.centre), np.asarray(p.size) / 2) for p in t.plates]
    if t.hole is not None:
        out.append((np.asarray(t.hole.centre), np.asarray(t.hole.size) / 2))
    return out


def _inside(xy: np.ndarray, centre: np.ndarray, half: np.ndarray, margin: float) -> bool:
    """Whether ``xy`` lies within the box grown by ``margin`` (negative: shrunk)."""
    return bool(np.all(np.abs(xy - centre) <= half + margin))


def _earlier_feet(event: Event, trial: Trial, touchdown: int, gait: TripodGait,
                  footholds: np.ndarray, start_xy: np.ndarray | None,
                  intended: dict[int, int] | None = None) -> list[tuple[str, np.ndarray]]:
    """Where feet stand before the intended landing, each with what it is: every foot at the
    start, then every landing up to the intended one's time except the intended landings
    (``intended``: event leg -> its landing, default every event leg's ``touchdown``)."""
    legs = gait.robot.model.leg_names
    t_land = gait.landing_time(trial.leg, touchdown)  # type: ignore[arg-type]
    n = min(touchdown, footholds.shape[1] - 1)
    out = [] if start_xy is None else [
        (f"{leg}'s foot stands on the event when the walk starts", np.asarray(xy))
        for leg, xy in zip(legs, start_xy, strict=True)]
    for j, leg in enumerate(legs):
        for m in range(footholds.shape[1]):
            if gait.landing_time(leg, m) > t_land + 1e-9:
                break
            if not (j in event.legs and m == _landing(intended, j, n)):
                out.append((f"{leg}'s landing {m} reaches the event before {trial.leg}'s",
                            footholds[j, m]))
    return out


def _landing(intended: dict[int, int] | None, leg: int, n: int) -> int:
    """The intended landing of event leg ``leg`` (``n`` unless ``intended`` says)."""
    return n if intended is None else intended.get(leg, n)


def _cut(lo: np.ndarray, hi: np.ndarray, target: np.ndarray, p: np.ndarray,
         r: float) -> tuple[np.ndarray, np.ndarray]:
    """The box [lo, hi] cut back on one side so that a foot of radius ``r`` at ``p`` is off
    it, keeping ``target``: the side that keeps the most area (no cut that loses target)."""
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for axis in (0, 1):
        for side, bound in ((1, p[axis] - r - CLEARANCE), (-1, p[axis] + r + CLEARANCE)):
            a, b = lo.copy(), hi.copy()
            if side == 1 and bound > target[axis]:
                b[axis] = min(b[axis], bound)
            elif side == -1 and bound < target[axis]:
                a[axis] = max(a[axis], bound)
            else:
                continue
            area = float(np.prod(np.maximum(b - a, 0.0)))
            if best is None or area > best[0]:
                best = (area, a, b)
    return (lo, hi) if best is None else (best[1], best[2])


def fit_event(event: Event, trial: Trial, touchdown: int, gait: TripodGait,
              footholds: np.ndarray, foot_radius: float,
              start_xy: np.ndarray | None = None,
              intended: dict[int, int] | None = None) -> Event:
    """``event`` with each plate, patch or hole cut back, one side at a time, until no foot
    that stands or lands before the intended landing overlaps it, each keeping its own
    intended foothold (the sizes the scenario derives are an upper bound; a neighbour's
    track can make them smaller on this robot). A push is returned as it is. ``gait`` is
    anything with the robot and ``landing_time(leg, n)`` (the course's
    :class:`~hexsim.experiment.scenario.course.CoursePlan` too); ``intended`` maps an event
    leg to its intended landing when they differ (default ``touchdown`` for each)."""
    t = event.terrain
    if trial.leg is None or (not t.plates and t.hole is None):
        return event
    feet = _earlier_feet(event, trial, touchdown, gait, footholds, start_xy, intended)
    n = min(touchdown, footholds.shape[1] - 1)
    targets = [footholds[j, _landing(intended, j, n)] for j in event.legs]

    def fitted(centre: tuple[float, float], size: tuple[float, float],
               target: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        lo = np.asarray(centre) - np.asarray(size) / 2
        hi = np.asarray(centre) + np.asarray(size) / 2
        for _, p in feet:
            if np.all(p >= lo - foot_radius) and np.all(p <= hi + foot_radius):
                lo, hi = _cut(lo, hi, target, p, foot_radius)
        c, e = (lo + hi) / 2, np.maximum(hi - lo, 1e-6)
        return (float(c[0]), float(c[1])), (float(e[0]), float(e[1]))

    plates = []
    for k, plate in enumerate(t.plates):
        c, e = fitted(plate.centre, plate.size, targets[min(k, len(targets) - 1)])
        plates.append(replace(plate, centre=c, size=e))
    hole = t.hole
    if hole is not None:
        c, e = fitted(hole.centre, hole.size, targets[0])
        hole = replace(hole, centre=c, size=e)
    return event._replace(terrain=replace(t, plates=tuple(plates), hole=hole))


def event_conflicts(event: Event, trial: Trial, touchdown: int, gait: TripodGait,
                    footholds: np.ndarray, foot_radius: float,
                    start_xy: np.ndarray | None = None,
                    intended: dict[int, int] | None = None) -> str | None:
    """Why ``trial``'s ``event`` (placed at landing ``touchdown`` of the trial's leg) is not
    a clean test, or None.

    Args:
        footholds: (L, k, 2) measured plain-floor footholds [m, world].
        foot_radius: the feet's sphere radius [m].
        start_xy: (L, 2) where the feet stand when the walk starts [m, world], if known.
        intended: event leg -> its intended landing (default: ``touchdown`` for each).
    """
    areas = _areas(event)
    if not areas or trial.leg is None:
        return None
    legs = gait.robot.model.leg_names
    n = min(touchdown, footholds.shape[1] - 1)
    for j in event.legs:
        if not any(_inside(footholds[j, _landing(intended, j, n)], c, h, -foot_radius)
                   for c, h in areas):
            return f"{legs[j]}'s foot would not land fully on the event"
    for why, xy in _earlier_feet(event, trial, touchdown, gait, footholds, start_xy,
                                 intended):
        if any(_inside(xy, c, h, foot_radius) for c, h in areas):
            return why
    return None
