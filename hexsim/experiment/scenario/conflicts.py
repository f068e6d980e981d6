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

import numpy as np

from hexgait import TripodGait
from hexsim.experiment.scenario.placement import Event
from hexsim.experiment.scenario.trial import Trial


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


def event_conflicts(event: Event, trial: Trial, touchdown: int, gait: TripodGait,
                    footholds: np.ndarray, foot_radius: float,
                    start_xy: np.ndarray | None = None) -> str | None:
    """Why ``trial``'s ``event`` (placed at landing ``touchdown`` of the trial's leg) is not
    a clean test, or None.

    Args:
        footholds: (L, k, 2) measured plain-floor footholds [m, world].
        foot_radius: the feet's sphere radius [m].
        start_xy: (L, 2) where the feet stand when the walk starts [m, world], if known.
    """
    areas = _areas(event)
    if not areas or trial.leg is None:
        return None
    legs = gait.robot.model.leg_names
    t_land = gait.landing_time(trial.leg, touchdown)
    n = min(touchdown, footholds.shape[1] - 1)
    for j in event.legs:
        if not any(_inside(footholds[j, n], c, h, -foot_radius) for c, h in areas):
            return f"{legs[j]}'s foot would not land fully on the event"
    for j, leg in enumerate(legs):
        if start_xy is not None and any(_inside(start_xy[j], c, h, foot_radius)
                                        for c, h in areas):
            return f"{leg}'s foot stands on the event when the walk starts"
        for m in range(footholds.shape[1]):
            if gait.landing_time(leg, m) > t_land + 1e-9:
                break
            if j in event.legs and m == n:
                continue  # the intended landing
            if any(_inside(footholds[j, m], c, h, foot_radius) for c, h in areas):
                return f"{leg}'s landing {m} reaches the event before {trial.leg}'s"
    return None
