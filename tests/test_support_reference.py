"""The fast paths of the support rule agree with its reference (hexrun.model.support_reference).

SupportPredictor (vectorised numpy) and hexrun's compiled kernel (numba) against the
per-configuration loop: exactly for what is discrete (which facets, which tips touch, which
facet is primary, supported or not), to 1e-12 m or rad for the floats. Configurations: the
default robot near its stance and anywhere in its joint box, generated robots of 3 to 8 legs
(hexsim/synthetic/robots.py), clouds of random tips, and hand-made degenerate stances (collinear and
coincident tips, the CoM on an edge or above a vertex, four or more coplanar tips).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from hexrun.model import support
from hexrun.model.kinematics import HexapodModel
from hexrun.model.robot import Robot
from hexrun.model.support import SupportPredictor
from hexrun.model.support_reference import (
    EDGE_TOL,
    PLANE_TOL,
    Resting,
    resting_facets_reference,
)
from hexsim.synthetic.robots import HexapodSpec

ATOL = 1e-12  # [m] or [rad]
TOL = 1e-3  # [m] contact tolerance of the generated cases
H = 0.35  # [m]


def test_the_reference_has_the_fast_paths_tolerances() -> None:
    assert PLANE_TOL == support.PLANE_TOL and EDGE_TOL == support._EDGE_TOL


# --------------------------------------------------------------------------- configurations
def robot_sample(model: HexapodModel, q0: np.ndarray, n: int, seed: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Tips and CoM of n configurations: most near q0 at several spreads, some anywhere."""
    rng = np.random.default_rng(seed)
    spread = rng.choice([0.05, 0.2, 0.5], size=(n, 1))
    Q = q0 + spread * rng.normal(size=(n, model.nq))
    anywhere = rng.random(n) < 0.3
    Q[anywhere] = rng.uniform(model.lower, model.upper, (int(anywhere.sum()), model.nq))
    Q = np.clip(Q, model.lower, model.upper)
    return model.tips_in_body(Q), model.com_in_body(Q)


def generated_robot(n_legs: int) -> tuple[HexapodModel, np.ndarray]:
    """A radially symmetric robot of n_legs legs (hexsim/synthetic/robots.py) and its standing q."""
    spec = HexapodSpec(name=f"legs{n_legs}", legs=tuple(f"leg{i}" for i in range(n_legs)),
                       mount_step_deg=360.0 / n_legs)
    feet = [spec.foot_frame.replace("{leg}", leg) for leg in spec.legs]
    model = HexapodModel(spec.urdf(), spec.base_link, list(spec.legs), feet)
    return model, np.tile(np.radians(spec.ik_seed_deg), n_legs)


def tip_cloud(n_legs: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Tips around a circle below B, raised or lowered at random, and a CoM near B."""
    rng = np.random.default_rng(seed)
    angle = 2 * np.pi * (np.arange(n_legs) + rng.uniform(-0.3, 0.3, (n, n_legs))) / n_legs
    radius = rng.uniform(0.15, 0.35, (n, n_legs))
    z = -H + rng.choice([0.0, 0.02], (n, n_legs)) * rng.random((n, n_legs))
    tips = np.stack([radius * np.cos(angle), radius * np.sin(angle), z], axis=-1)
    com = rng.normal(0.0, [0.08, 0.08, 0.03], (n, 3))
    com[:, 2] -= 0.05
    return tips, com


def hexagon(z: float = -H) -> np.ndarray:
    return np.array([[0.31, 0.25, z], [0.31, -0.25, z], [0.0, 0.37, z],
                     [0.0, -0.37, z], [-0.31, 0.25, z], [-0.31, -0.25, z]])


def tilted(tips: np.ndarray, com: np.ndarray, roll: float, pitch: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Tips and CoM seen from a body rolled and pitched about L."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    R = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]) @ np.array([[1, 0, 0], [0, cr, -sr],
                                                                     [0, sr, cr]])
    return tips @ R, com @ R


def _degenerate() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    square = np.array([[0.1, 0.1, -H], [0.1, -0.1, -H], [-0.1, -0.1, -H], [-0.1, 0.1, -H]])
    line = np.stack([np.linspace(-0.3, 0.3, 6), np.zeros(6), np.full(6, -H)], axis=1)
    tripod = hexagon()
    tripod[[1, 2, 5], 2] += 0.04
    a, b = tripod[0], tripod[3]
    cases = {
        "all-collinear": (line, np.array([0.0, 0.0, -0.05])),
        "all-collinear-com-off": (line, np.array([0.0, 0.1, -0.05])),
        "all-coincident": (np.tile([0.1, 0.0, -H], (5, 1)), np.array([0.0, 0.0, -0.05])),
        # within EDGE_TOL of a line: a plane, but a contact polygon without an inside
        "sliver": (np.array([[-0.2, 0.0, -H], [0.0, 0.0, -H], [0.2, 0.0, -H], [0.1, 5e-8, -H]]),
                   np.array([0.0, 2e-8, -0.05])),
        "three-collinear": (np.array([[-0.2, 0.0, -H], [0.0, 0.0, -H], [0.2, 0.0, -H]]),
                            np.array([0.0, 0.0, -0.05])),
        "square-midpoint": (np.vstack([square, [[0.1, 0.0, -H]]]), np.array([0.02, 0.0, -0.1])),
        "square-coincident": (np.vstack([square, square[:2]]), np.array([0.03, 0.0, -0.1])),
        "square-com-on-edge": (square, np.array([0.1, 0.03, -0.1])),
        "square-com-on-corner": (square, np.array([0.1, 0.1, -0.1])),
        "square-com-centre": (square, np.array([0.0, 0.0, -0.1])),
        "hexagon-level": (hexagon(), np.array([0.01, -0.02, -0.05])),
        "hexagon-com-on-edge": (hexagon(), np.array([0.31, 0.0, -0.05])),
        "tripod-com-on-edge": (tripod, np.array([*(0.4 * a[:2] + 0.6 * b[:2]), -0.05])),
        "tripod-com-outside": (tripod, np.array([0.8, 0.3, -0.05])),
        "com-in-a-tip-plane": (hexagon(), np.array([0.0, 0.0, -H])),
    }
    for roll, pitch in ((0.1, 0.0), (-0.07, 0.05), (0.2, -0.15)):
        cases[f"hexagon-tilted-{roll}-{pitch}"] = tilted(hexagon(), np.array([0.02, 0.01, -0.05]),
                                                         roll, pitch)
        cases[f"square-com-on-edge-tilted-{roll}-{pitch}"] = tilted(
            square, np.array([-0.1, 0.05, -0.1]), roll, pitch)
    return cases


DEGENERATE = _degenerate()


# --------------------------------------------------------------------------- comparisons
def assert_predictor_agrees(tips: np.ndarray, com: np.ndarray, contact_tol: float,
                            min_margin: float = 0.0, every_facet: bool = True) -> list[Resting]:
    """SupportPredictor on the batch against the reference per configuration."""
    sp = SupportPredictor(tips.shape[1], contact_tol, min_margin, every_facet)
    s = sp.predict(tips, com, with_margin=True)
    refs = []
    for k in range(len(tips)):
        ref = resting_facets_reference(tips[k], com[k], contact_tol, min_margin, every_facet)
        rows = np.flatnonzero(s.facet_row == k)
        where = f"configuration {k}: tips {tips[k].tolist()}, com {com[k].tolist()}"
        assert s.stable[k] == ref.stable, where
        assert len(rows) == len(ref.facets), where
        for name, got in (("normal", s.facet_normal), ("roll", s.facet_roll),
                          ("pitch", s.facet_pitch), ("margin", s.facet_margin)):
            want = [getattr(f, name) for f in ref.facets]
            np.testing.assert_allclose(got[rows], want, rtol=0, atol=ATOL, err_msg=where)
        np.testing.assert_allclose(s.margin[k], ref.margin, rtol=0, atol=ATOL, err_msg=where)
        primary = int(s.primary[k] - rows[0])
        if primary != ref.primary:  # a tie: two triples of one plane
            np.testing.assert_allclose(ref.facets[primary].normal,
                                       ref.facets[ref.primary].normal, rtol=0, atol=ATOL)
        facet = ref.facets[primary]
        np.testing.assert_array_equal(s.contact[k], facet.contact, err_msg=where)
        np.testing.assert_allclose([s.height[k], s.roll[k], s.pitch[k]],
                                   [facet.height, facet.roll, facet.pitch], rtol=0, atol=ATOL)
        refs.append(ref)
    return refs


def assert_kernel_agrees(tips: np.ndarray, com: np.ndarray, contact_tol: float) -> None:
    """hexrun's compiled M_stable kernel, function by function, against the reference."""
    pytest.importorskip("numba", reason="the kernel needs numba")
    from hexrun.kernels import compiled

    kernel = compiled()[0]
    n, L = tips.shape[:2]
    sp = SupportPredictor(L, contact_tol)  # the tables of hexcache's checker
    tri = np.ascontiguousarray(sp._tri, dtype=np.int64)
    others = np.ascontiguousarray(sp._others, dtype=np.int64).reshape(len(tri), L - 3)
    pairs = np.ascontiguousarray(sp._pairs, dtype=np.int64)
    tri_data = np.empty((len(tri), kernel.TRI_COLUMNS))
    chosen = np.empty(len(tri), dtype=np.int64)
    contact = np.empty(L, dtype=np.int64)
    no_box = (np.zeros((L, 3)), np.ones(3))  # cuboid centres and half edges: not checked
    for k in range(n):
        t_k, c_k = np.ascontiguousarray(tips[k]), np.ascontiguousarray(com[k])
        ref = resting_facets_reference(t_k, c_k, contact_tol)
        where = f"configuration {k}: tips {t_k.tolist()}, com {c_k.tolist()}"
        kernel.support_planes(t_k, c_k, tri, others, tri_data)
        resting = [tuple(tri[t]) for t in np.flatnonzero(tri_data[:, kernel._HOLDS] > 0)]
        assert resting == ([f.triple for f in ref.facets] if ref.rests else []), where
        count = kernel.facets_to_check(tri_data, chosen, True)
        assert [tuple(tri[t]) for t in chosen[:count]] == resting, where
        if not ref.rests:
            assert kernel.facets_to_check(tri_data, chosen, False) == 0
            continue
        assert kernel.facets_to_check(tri_data, chosen, False) == 1
        primary = [f.triple for f in ref.facets].index(tuple(tri[chosen[0]]))
        if primary != ref.primary:  # a tie: two triples of one plane
            np.testing.assert_allclose(ref.facets[primary].normal,
                                       ref.facets[ref.primary].normal, rtol=0, atol=ATOL)
        for f in ref.facets:
            t = int(np.flatnonzero((tri == f.triple).all(axis=1))[0])
            norm = tri_data[t, kernel._NORM]
            unit = tri_data[t, kernel._NX:kernel._NORM] / norm
            np.testing.assert_allclose(unit, f.normal, rtol=0, atol=ATOL, err_msg=where)

            def meets(margin: float, roll: float = 4.0, pitch: float = 2.0,
                      case: tuple = (t_k, c_k, tri, tri_data, t, *no_box)) -> bool:
                """The kernel's margin (when > 0) and angle tests on this facet."""
                return kernel.facet_meets_constraints(*case, np.array([roll, pitch]), False,
                                                      True, contact_tol, margin, pairs, contact)

            meets(1e-300)  # fills ``contact`` with the kernel's contacts (own tips included)
            on = f.contact.copy()
            on[list(f.triple)] = True
            np.testing.assert_array_equal(contact.astype(bool), on, err_msg=where)
            margin = (kernel.polygon_margin(t_k, c_k, *unit, contact, pairs) if on.sum() > 3
                      else tri_data[t, kernel._INSIDE])
            np.testing.assert_allclose(margin, f.margin, rtol=0, atol=ATOL, err_msg=where)
            if f.margin > 2 * ATOL:  # the kernel's own decision on the margin
                assert meets(f.margin - ATOL) and not meets(f.margin + ATOL), where
            # and on the angles, at limits just either side of the facet's
            assert meets(0.0, abs(f.roll) + ATOL, abs(f.pitch) + ATOL), where
            if abs(f.roll) > ATOL:
                assert not meets(0.0, abs(f.roll) - ATOL), where
            if abs(f.pitch) > ATOL:
                assert not meets(0.0, 4.0, abs(f.pitch) - ATOL), where


# --------------------------------------------------------------------------- the default robot
@pytest.fixture(scope="module")
def default_sample(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    return robot_sample(robot.model, robot.q_nominal, 400, seed=19)


@pytest.mark.parametrize(("min_margin", "every_facet"),
                         [(0.0, True), (0.005, True), (0.02, True), (0.005, False)])
def test_predictor_agrees_on_the_default_robot(
        robot: Robot, default_sample: tuple[np.ndarray, np.ndarray], min_margin: float,
        every_facet: bool) -> None:
    tips, com = default_sample
    refs = assert_predictor_agrees(tips, com, robot.cmap.support.contact_tol, min_margin,
                                   every_facet)
    stable = np.array([r.stable for r in refs])
    assert stable.any() and not stable.all()  # both outcomes
    if every_facet:  # and the cases the rule is about
        assert sum(len(r.facets) > 1 for r in refs) > 10
        assert sum(not r.rests for r in refs) > 2
        assert sum(f.contact.sum() > 3 for r in refs for f in r.facets) > 10


def test_kernel_agrees_on_the_default_robot(
        robot: Robot, default_sample: tuple[np.ndarray, np.ndarray]) -> None:
    tips, com = default_sample
    assert_kernel_agrees(tips, com, robot.cmap.support.contact_tol)


# --------------------------------------------------------------------------- other robots
@pytest.mark.parametrize("n_legs", [3, 4, 5, 6, 7, 8])
def test_fast_paths_agree_on_generated_robots(n_legs: int) -> None:
    model, q0 = generated_robot(n_legs)
    tips, com = robot_sample(model, q0, 150 if n_legs < 7 else 80, seed=n_legs)
    refs = assert_predictor_agrees(tips, com, TOL, 0.01)
    assert any(r.stable for r in refs) and not all(r.stable for r in refs)
    assert_kernel_agrees(tips, com, TOL)


@pytest.mark.parametrize("n_legs", [3, 4, 5, 6, 7, 8])
def test_fast_paths_agree_on_tip_clouds(n_legs: int) -> None:
    tips, com = tip_cloud(n_legs, 150 if n_legs < 7 else 80, seed=100 + n_legs)
    for every_facet in (True, False):
        refs = assert_predictor_agrees(tips, com, 5e-3, 0.02, every_facet)
    assert any(r.stable for r in refs) and not all(r.stable for r in refs)
    assert_kernel_agrees(tips, com, 5e-3)


# --------------------------------------------------------------------------- degenerate stances
@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_fast_paths_agree_on_degenerate_stances(case: str) -> None:
    tips, com = DEGENERATE[case]
    for min_margin, every_facet in ((0.0, True), (0.01, True), (0.01, False)):
        assert_predictor_agrees(tips[None], com[None], TOL, min_margin, every_facet)
    assert_kernel_agrees(tips[None], com[None], TOL)


def test_degenerate_stances_by_hand() -> None:
    """What the reference itself says on a few of them, worked out by hand."""
    tips, com = DEGENERATE["all-collinear"]
    ref = resting_facets_reference(tips, com, TOL)
    assert not ref.rests and not ref.stable and len(ref.facets) == 1  # no plane at all
    tips, com = DEGENERATE["square-com-on-edge"]
    ref = resting_facets_reference(tips, com, TOL, min_margin=1e-6)
    assert ref.rests and not ref.stable and abs(ref.margin) < ATOL  # on the edge: no margin
    tips, com = DEGENERATE["square-midpoint"]  # a midpoint contact leaves the square's margin
    ref = resting_facets_reference(tips, com, TOL)
    assert ref.margin == pytest.approx(0.08, abs=ATOL)
    assert all(f.contact.all() for f in ref.facets)
    tips, com = DEGENERATE["square-coincident"]  # doubled corners change nothing
    assert resting_facets_reference(tips, com, TOL).margin == pytest.approx(0.07, abs=ATOL)
    tips, com = DEGENERATE["three-collinear"]
    assert not resting_facets_reference(tips, com, TOL).rests


# --------------------------------------------------------------------------- the rule itself
def test_resting_planes_are_the_hull_faces_that_hold_the_com() -> None:
    """Testing triples is exact: on generic tips the distinct planes the reference rests on
    are the faces of scipy's convex hull of the tips under the CoM whose polygon holds it."""
    tips_all, com_all = tip_cloud(6, 200, seed=7)
    tips_all = tips_all + np.random.default_rng(8).normal(0.0, 1e-4, tips_all.shape)
    checked = 0
    for tips, com in zip(tips_all, com_all, strict=True):
        ref = resting_facets_reference(tips, com, 1e-12)
        got = {tuple(np.round(f.normal, 9)) for f in ref.facets} if ref.rests else set()
        hull = ConvexHull(tips)
        want = set()
        for eq, simplex in zip(hull.equations, hull.simplices, strict=True):
            up, below = -eq[:3], eq[:3] @ com + eq[3]  # a . x + b <= 0 inside, |a| = 1
            proj = com + below * eq[:3] * -1.0  # the CoM projected onto the face's plane
            a, b, c = tips[simplex]
            w = np.linalg.solve(np.stack([b - a, c - a, up], axis=1), proj - a)
            if below < 0 and w[0] >= 0 and w[1] >= 0 and w[0] + w[1] <= 1:
                want.add(tuple(np.round(up, 9)))
        assert got == want
        checked += len(want) > 1
    assert checked > 5  # several configurations with two or more resting planes


def test_polygon_margin_is_the_hull_distance() -> None:
    """With four or more contacts the margin is the CoM's signed distance to the edges of
    the contacts' convex hull (scipy's, in the plane)."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = rng.integers(4, 9)
        xy = rng.uniform(-0.3, 0.3, (n, 2))
        tips = np.column_stack([xy, np.full(n, -H)])
        com = np.array([*rng.uniform(-0.35, 0.35, 2), -0.05])
        ref = resting_facets_reference(tips, com, TOL)
        hull = ConvexHull(xy)
        want = -np.max(hull.equations[:, :2] @ com[:2] + hull.equations[:, 2])
        for f in ref.facets:
            assert f.contact.all()
            assert f.margin == pytest.approx(want, abs=ATOL)
        assert ref.rests == (want >= -PLANE_TOL)


def test_facets_come_in_triple_order_and_ties_go_to_the_first() -> None:
    ref = resting_facets_reference(hexagon(), np.array([0.0, 0.0, -0.05]), TOL)
    triples = [f.triple for f in ref.facets]  # one level plane, seen by several triples
    assert len(triples) > 1 and triples == sorted(triples)
    assert set(triples) <= set(combinations(range(6), 3))
    assert ref.primary == 0
