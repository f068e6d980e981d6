"""The every-facet rule (issue 12, item 1): a configuration is stable only if it meets the
constraints on every facet it can rest on, checked against the support rule's reference
(:mod:`hexrun.model.support_reference`) on tips and CoM from pinocchio, and cuboids and
angles checked here with rotations built in the tests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from geometry_helpers import rot_x, rot_y
from pin_reference import pin_evaluate, pin_reference

from hexgait import TripodGait
from hexrun.artefact.reader import load
from hexrun.artefact.schema import SCHEMA_VERSION
from hexrun.config import RuntimeConfig
from hexrun.model.robot import Robot
from hexrun.model.support import SupportPredictor
from hexrun.model.support_reference import Facet, resting_facets_reference
from hexrun.stabiliser import Stabiliser

DATA = Path(__file__).resolve().parent / "data"
H = 0.35  # [m]


@dataclass(frozen=True)
class Limits:
    """Constraints of one set, SI units: cuboid centres (L, 3) in L and half edges (3,)."""

    centres: np.ndarray
    half: np.ndarray
    roll_limit: float
    pitch_limit: float
    mode: str
    min_margin: float
    contact_tol: float


def reference_inside(tips: np.ndarray, facets: list[Facet], limits: Limits) -> bool:
    """Membership under the every-facet rule for one configuration resting on these facets."""
    if not facets:
        return False
    for f in facets:
        if limits.min_margin > 0 and f.margin < limits.min_margin:
            return False
        if limits.mode != "tips" and (abs(f.roll) > limits.roll_limit
                                      or abs(f.pitch) > limits.pitch_limit):
            return False
        if limits.mode != "orientation":
            tips_local = tips @ (rot_y(f.pitch) @ rot_x(f.roll)).T
            if np.any(np.abs(tips_local - limits.centres) > limits.half):
                return False
    return True


def boundary_distance(tips: np.ndarray, com: np.ndarray, facets: list[Facet],
                      limits: Limits) -> float:
    """How close one configuration is to a threshold of the rule: the smallest slack of any
    test on these (loosely found) facets [m or rad]; nearer than ~1e-7 may go either way."""
    slack = [np.inf]
    for f in facets:
        slack += [abs(f.inside), abs(f.normal @ com + f.height), abs(f.margin - limits.min_margin),
                  abs(abs(f.roll) - limits.roll_limit), abs(abs(f.pitch) - limits.pitch_limit)]
        tips_local = tips @ (rot_y(f.pitch) @ rot_x(f.roll)).T
        slack.append(float(np.min(np.abs(np.abs(tips_local - limits.centres) - limits.half))))
    return float(min(slack))


@pytest.fixture(scope="module")
def sample(robot: Robot, default_config: object, default_urdf_path: Path
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Configurations near the gait cycle (jittered, generic position) with their tips and
    CoM from pinocchio."""
    cycle = TripodGait(robot, default_config.gait).cycle(120)  # type: ignore[attr-defined]
    rng = np.random.default_rng(12)
    Q = cycle.q[rng.integers(0, len(cycle.q), 1000)] + rng.normal(0.0, 0.03, (1000, 18))
    Q = np.clip(Q, robot.model.lower, robot.model.upper)
    ref = pin_reference(default_urdf_path.read_text(encoding="utf-8"), robot.model.foot_frames)
    res = pin_evaluate(ref, robot.model.joint_names, Q)
    return Q, res.tips, res.com


def limits_of(robot: Robot, inner: bool) -> Limits:
    c = robot.cmap.constraints
    return Limits(c.centres_in_local, c.inner_half if inner else c.outer_half, c.roll_limit,
                  c.pitch_limit, c.mode, robot.cmap.min_margin, robot.cmap.support.contact_tol)


@pytest.mark.parametrize("inner", [True, False], ids=["M_stable", "M_constr"])
def test_membership_agrees_with_the_reference(
        robot: Robot, sample: tuple[np.ndarray, np.ndarray, np.ndarray], inner: bool) -> None:
    Q, tips, com = sample
    limits = limits_of(robot, inner)
    assert limits.min_margin > 0  # the default demands a margin
    got = robot.cmap.in_stable(Q) if inner else robot.cmap.in_constr(Q)
    legacy = robot.cmap.with_facet_rule(False)
    old = legacy.in_stable(Q) if inner else legacy.in_constr(Q)
    checked = multi = differs = 0
    for k in range(len(Q)):
        near = resting_facets_reference(tips[k], com[k], limits.contact_tol, plane_tol=1e-6)
        if boundary_distance(tips[k], com[k], near.facets, limits) < 1e-7:
            continue  # float rounding may decide either way
        ref = resting_facets_reference(tips[k], com[k], limits.contact_tol)
        facets = ref.facets if ref.rests else []
        want = reference_inside(tips[k], facets, limits)
        assert got[k] == want, k
        checked += 1
        multi += len(facets) > 1
        differs += old[k] != want
    assert checked > 900 and 0.2 < got.mean() < 0.9
    assert multi > 100  # the sample holds many configurations with several facets ...
    assert differs > 5  # ... and the least-tilted rule gets some of them wrong


def two_facet_stance() -> tuple[np.ndarray, np.ndarray]:
    """Tripod lf, rm, lr on the ground, the other tripod lifted 40 mm, the CoM 30 mm from
    the lf-rm edge: the robot can rest level on lf-rm-lr and, tilted, on lf-rf-rm."""
    tips = np.array([[0.31, 0.25, -H], [0.31, -0.25, -H + 0.04], [0.0, 0.37, -H + 0.04],
                     [0.0, -0.37, -H], [-0.31, 0.25, -H], [-0.31, -0.25, -H + 0.04]])
    edge = tips[3, :2] - tips[0, :2]
    inward = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)  # towards lr
    com_xy = 0.5 * (tips[0, :2] + tips[3, :2]) + 0.03 * inward
    return tips, np.array([*com_xy, -0.05])


def test_support_reports_every_resting_facet_and_the_least_margin() -> None:
    tips, com = two_facet_stance()
    ref = resting_facets_reference(tips, com, 1e-3).facets
    assert len(ref) == 2 and all(f.inside > 0.005 for f in ref)  # the case the rule is about
    sp = SupportPredictor(6, 1e-3)
    s = sp.predict(tips[None], com[None], with_margin=True)
    assert s.stable[0]
    got = sorted(zip(s.facet_roll, s.facet_pitch, s.facet_margin, strict=True))
    want = sorted((f.roll, f.pitch, f.margin) for f in ref)
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert s.margin[0] == pytest.approx(min(f.margin for f in ref), abs=1e-12)
    # the primary facet is the least tilted one, as before
    level = max(ref, key=lambda f: f.normal[2])
    assert (s.roll[0], s.pitch[0]) == pytest.approx((level.roll, level.pitch), abs=1e-12)
    # the margin demanded on every facet: between the two facets' margins only the level one
    # would pass, and that is not enough
    between = 0.5 * (ref[0].margin + ref[1].margin)
    assert not SupportPredictor(6, 1e-3, min_margin=between).predict(tips[None], com[None]
                                                                     ).stable[0]
    assert SupportPredictor(6, 1e-3, min_margin=between, every_facet=False).predict(
        tips[None], com[None]).stable[0] == (level.margin >= between)
    assert s.facet_row.tolist() == [0, 0] and s.primary[0] in (0, 1)


def test_a_golden_file_of_the_current_schema_uses_the_rule() -> None:
    cache = load(DATA / f"golden_v{SCHEMA_VERSION}.h5", check_points="all")
    assert cache.cmap.every_facet and cache.notes == ()
    assert load(DATA / "golden_v1.2.h5").cmap.every_facet


@pytest.mark.parametrize("version", ["1.0", "1.1"])
def test_older_files_load_under_their_rule_with_a_note(version: str) -> None:
    cache = load(DATA / f"golden_v{version}.h5", check_points="all")
    assert not cache.cmap.every_facet  # checked under the rule they were grown with
    note = cache.notes[0]
    assert f"schema {version}" in note and "least tilted" in note and "hexcache build" in note
    stab = Stabiliser(cache, RuntimeConfig())
    assert stab.cmap.every_facet
    assert np.all(stab.cmap.with_mode(cache.constraints.mode).in_stable(stab.points))
    assert len(stab.points) <= cache.n_points
    assert stab.notes[0] == note
    stab.close()
