"""Which constraints the runtime checks, and which points of P it may recover to.

The artefact's points lie in M_stable under the constraints stored with them. The runtime
detects and recovers in its own mode and, when given the robot's configured constraint map,
under those constraints; :func:`runtime_cloud` compares the two and refuses a mismatch
(:class:`~hexrun.errors.ConstraintMismatchError`, naming both values) unless
``on_constraint_mismatch = "use_artefact"``, which runs with the artefact's constraints in
the runtime's mode and keeps only the points of P inside that M_stable. Files grown under the
least-tilted-facet rule (schema 1.0/1.1) are always used that way (docs/runtime.md).
:func:`runtime_scaled` derives the lengths a runtime config leaves out from the foot reach of
the robot the artefact was built for.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.artefact.schema import REBUILD_HINT
from hexrun.config import MODES, RuntimeConfig, scaled_to
from hexrun.errors import ArtefactValueError, ConfigError, ConstraintMismatchError
from hexrun.index import KDIndex
from hexrun.model.constraints import ConstraintMap

SERVES = {"both": frozenset(MODES), "tips": frozenset({"tips"}),
          "orientation": frozenset({"orientation"})}
"""Runtime modes whose M_stable contains an artefact mode's M_stable (a "both" point meets
the cuboids and Θ, so it serves every mode)."""


class RuntimeCloud(NamedTuple):
    """What the stabiliser runs with: its constraint map, the points of P it may use with
    their KD-tree, and notes on what was left out or overridden (one line each)."""

    cmap: ConstraintMap
    points: np.ndarray
    index: KDIndex
    notes: tuple[str, ...]


def _mm(v: np.ndarray) -> str:
    return " x ".join(f"{1000 * x:g}" for x in np.asarray(v).reshape(-1)) + " mm"


def differences(stored: ConstraintMap, mode: str, expected: ConstraintMap | None) -> list[str]:
    """What the artefact's constraint map does not share with the runtime's (its ``mode`` and,
    when given, the ``expected`` map of the robot's config), one phrase each."""
    out = []
    a = stored.constraints
    if mode not in SERVES[a.mode]:
        out.append(f"mode {a.mode!r} (artefact) does not cover mode {mode!r} (runtime)")
    if expected is None:
        return out
    e = expected.constraints
    if stored.model.urdf_text != expected.model.urdf_text:
        out.append("the robot's URDF differs")
    elif not np.allclose(a.centres_in_local, e.centres_in_local, rtol=0, atol=1e-9):
        gap = float(np.max(np.abs(a.centres_in_local - e.centres_in_local)))
        out.append(f"cuboid centres (nominal tips) differ by up to {1000 * gap:.3g} mm")
    for name, x, y in (("outer cuboids D", 2 * a.outer_half, 2 * e.outer_half),
                       ("inner cuboids d", 2 * a.inner_half, 2 * e.inner_half)):
        if not np.allclose(x, y, rtol=0, atol=1e-9):
            out.append(f"{name} {_mm(x)} (artefact) vs {_mm(y)} (runtime)")
    for name, x, y in (("roll limit", a.roll_limit, e.roll_limit),
                       ("pitch limit", a.pitch_limit, e.pitch_limit)):
        if abs(x - y) > 1e-12:
            out.append(f"{name} {np.degrees(x):g} deg (artefact) vs {np.degrees(y):g} deg "
                       "(runtime)")
    for name, x, y in (("contact tolerance", stored.support.contact_tol,
                        expected.support.contact_tol),
                       ("stability margin", stored.min_margin, expected.min_margin)):
        if abs(x - y) > 1e-12:
            out.append(f"{name} {1000 * x:g} mm (artefact) vs {1000 * y:g} mm (runtime)")
    return out


def runtime_cloud(cache: StableCache, config: RuntimeConfig,
                  expected: ConstraintMap | None = None) -> RuntimeCloud:
    """The constraint map, points and index the stabiliser uses (module docstring).

    Raises:
        ConstraintMismatchError: the constraints differ and the policy is "refuse".
        ArtefactValueError: no point of P is inside the runtime's M_stable.
    """
    found = differences(cache.cmap, config.mode, expected)
    if found and config.on_constraint_mismatch == "refuse":
        raise ConstraintMismatchError(found, str(cache.path))
    cmap = cache.cmap.with_mode(config.mode).with_facet_rule(True)
    notes = cache.notes + tuple(f"constraint mismatch, the artefact's used: {d}" for d in found)
    if not found and cache.cmap.every_facet:
        return RuntimeCloud(cmap, cache.points, cache.index, notes)
    usable = cmap.in_stable(cache.points)
    if usable.all():
        return RuntimeCloud(cmap, cache.points, cache.index, notes)
    if not usable.any():
        raise ArtefactValueError(f"none of the {cache.n_points} points is in the runtime's "
                                 f"M_stable; {REBUILD_HINT}", file=str(cache.path))
    points = cache.points[usable]
    points.setflags(write=False)
    left = f"{cache.n_points - len(points)} of the {cache.n_points} points of P are outside " \
           "the runtime's M_stable and are not used"
    return RuntimeCloud(cmap, points, KDIndex.build(points), (*notes, left))


def runtime_scaled(cache: StableCache, config: RuntimeConfig) -> RuntimeConfig:
    """``config`` with the lengths it leaves out derived from the foot reach stored with the
    artefact (its build config's ``stance.foot_reach``) and the joint speed from the slowest
    joint's velocity limit in its URDF (:func:`hexrun.config.scaled_to`).

    Raises:
        ArtefactValueError: a value is unset and the artefact stores nothing valid to derive
            it from.
    """
    stance = cache.config.get("stance") if isinstance(cache.config, dict) else None
    reach = stance.get("foot_reach") if isinstance(stance, dict) else None
    limits = np.asarray(cache.model.velocity_limit, dtype=float)
    slowest = float(limits.min()) if limits.size else math.nan
    try:
        return scaled_to(config, reach, slowest)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise ArtefactValueError(
            f"the unset [runtime] values cannot be derived from it ({exc.key}: "
            f"{exc.value!r}): set track_travel_mm, track_speed_mm_s, path_tip_step_mm and "
            "joint_speed_rad_s", file=str(cache.path)) from None
