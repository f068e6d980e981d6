"""The compiled M_stable kernel (hexrun.kernels.stable, which hexcache's build checks with)
decides exactly as hexrun's numpy code.

The comparison is with hexrun's own ``ConstraintMap.in_stable`` (whatever rule hexrun
implements), so a change of hexrun's support or constraint rule that the kernel does not
follow fails here (both are checked against the support rule's reference,
:mod:`hexrun.model.support_reference`, in tests/test_support_reference.py). States: the
default robot near its gait cycle (every mode, with and without a stability margin), two
generated robots of other shapes, and every edge of the golden artefact plus edges the RRT
would propose from its nodes. The build without numba is checked end to end.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from hexcache.forest import cycle_box
from hexcache.validity import SLOWER_NOTE, CompiledValidity, NumpyValidity, validity_for
from hexgait import TripodGait
from hexrun.artefact.reader import load
from hexrun.config import MODES, HexstabConfig
from hexrun.model.constraints import ConstraintMap, Constraints
from hexrun.model.kinematics import HexapodModel
from hexrun.model.robot import Robot

pytest.importorskip("numba", reason="the compiled kernel needs numba (pip install '.[fast]')")

DATA = Path(__file__).resolve().parent / "data"
GOLDEN = sorted(DATA.glob("golden_v*.h5"))
ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"


def _near_cycle(robot: Robot, config: HexstabConfig, n: int, seed: int) -> np.ndarray:
    """Configurations around the gait cycle at several spreads (about a third inside
    M_stable), plus uniform samples of the forest's sampling box (almost all outside)."""
    cycle = TripodGait(robot, config.gait).cycle()
    rng = np.random.default_rng(seed)
    sigma = rng.choice([0.005, 0.02, 0.05, 0.1], size=(n, 1))
    q = cycle.q[rng.integers(0, len(cycle.q), n)] + rng.normal(size=(n, robot.model.nq)) * sigma
    lo, hi = cycle_box(cycle.q, config.build.bounds_margin, robot.model.lower, robot.model.upper)
    box = rng.random(n) < 0.1
    q[box] = rng.uniform(lo, hi, (int(box.sum()), robot.model.nq))
    return q


def _assert_same(cmap: ConstraintMap, q: np.ndarray) -> np.ndarray:
    reference = cmap.in_stable(q)  # hexrun's numpy code
    compiled = CompiledValidity(cmap).states_valid(q)
    differ = np.flatnonzero(reference != compiled)
    assert differ.size == 0, (
        f"{differ.size} of {len(q)} decisions differ, e.g. q = {q[differ[0]].tolist()} "
        f"(hexrun: {reference[differ[0]]})")
    return reference


def _variants(robot: Robot) -> dict[str, ConstraintMap]:
    cmap = robot.cmap
    out = {f"{mode}": cmap.with_mode(mode) for mode in MODES}
    for margin in (0.0, 0.02, 0.06):  # none; the margin's polygon code path, tight and loose
        out[f"both-margin{margin}"] = ConstraintMap(cmap.model, cmap.constraints,
                                                    cmap.support.contact_tol, min_margin=margin)
    # the rule of schema 1.0/1.1 artefacts: the least tilted resting facet only
    out["both-least-tilted"] = cmap.with_facet_rule(False)
    return out


VARIANTS = ["tips", "orientation", "both", "both-margin0.0", "both-margin0.02",
            "both-margin0.06", "both-least-tilted"]


@pytest.mark.parametrize("variant", VARIANTS)
def test_kernel_decides_as_hexrun_near_the_cycle(robot: Robot, default_config: HexstabConfig,
                                                  variant: str) -> None:
    cmap = _variants(robot)[variant]
    q = _near_cycle(robot, default_config, 40_000, seed=VARIANTS.index(variant))
    inside = _assert_same(cmap, q)
    assert 0.05 < inside.mean() < 0.95, inside.mean()  # both outcomes well represented


@pytest.mark.slow
def test_kernel_decides_as_hexrun_on_a_million_states(robot: Robot,
                                                      default_config: HexstabConfig) -> None:
    for variant, cmap in _variants(robot).items():
        q = _near_cycle(robot, default_config, 1_000_000 if variant == "both" else 200_000,
                        seed=7)
        inside = _assert_same(cmap, q)
        assert 0.05 < inside.mean() < 0.95, (variant, inside.mean())


def _generated_robot(n_legs: int, joints: int,
                     seed: int) -> tuple[str, list[str], list[str], np.ndarray]:
    """A robot with ``n_legs`` legs of ``joints`` revolute joints around its body, with
    irregular mounts, axes and masses (not the default robot's shape): URDF text, leg names,
    foot links and a standing configuration (every pitch joint bent 0.6 rad downwards)."""
    rng = np.random.default_rng(seed)
    links = ['<link name="body"><inertial><origin xyz="0.01 -0.005 0.02"/><mass value="1.5"/>'
             '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
             '</link>']
    legs, feet, q0 = [], [], []
    for leg in range(n_legs):
        name = f"g{leg}"
        legs.append(name)
        yaw = 2 * np.pi * (leg + 0.5) / n_legs + rng.normal(0, 0.05)
        parent = "body"
        origin = f"{0.12 * np.cos(yaw):.4f} {0.09 * np.sin(yaw):.4f} {rng.normal(0, 0.005):.4f}"
        rpy = f"0 0 {yaw:.4f}"
        for j in range(joints):
            child = f"{name}_l{j}"
            down = 1 if rng.random() < 0.5 else -1  # a rotation about +y turns x downwards
            axis = "0 0 1" if j == 0 else f"0 {down} 0"
            q0.append(0.0 if j == 0 else 0.6 * down / (joints - 1))
            links.append(
                f'<joint name="{name}_j{j}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{origin}" rpy="{rpy}"/>'
                f'<axis xyz="{axis}"/><limit lower="-2.5" upper="2.5" effort="1" velocity="5"/>'
                f'</joint><link name="{child}"><inertial><origin xyz="0.03 0 0"/>'
                f'<mass value="{0.05 + 0.05 * rng.random():.3f}"/><inertia ixx="1e-5" ixy="0" '
                f'ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>')
            parent, origin, rpy = child, f"{0.06 + 0.04 * rng.random():.4f} 0 0", "0 0 0"
        links.append(f'<joint name="{name}_foot_joint" type="fixed"><parent link="{parent}"/>'
                     f'<child link="{name}_foot"/><origin xyz="0.12 0 0"/></joint>'
                     f'<link name="{name}_foot"/>')
        feet.append(f"{name}_foot")
    urdf = '<?xml version="1.0"?><robot name="gen">' + "".join(links) + "</robot>"
    return urdf, legs, feet, np.array(q0)


@pytest.mark.parametrize(("n_legs", "joints"), [(4, 2), (8, 4)])
def test_kernel_decides_as_hexrun_on_other_robots(n_legs: int, joints: int) -> None:
    urdf, legs, feet, q0 = _generated_robot(n_legs, joints, seed=n_legs)
    model = HexapodModel(urdf, "body", legs, feet)
    rng = np.random.default_rng(n_legs)
    centres = model.tips_in_body(q0)  # the cuboids centred on the standing tips
    for mode in MODES:
        cons = Constraints(centres, np.array([0.06, 0.05, 0.08]), np.array([0.05, 0.04, 0.07]),
                           np.radians(8.0), np.radians(8.0), mode)
        for margin in (0.0, 0.01):
            cmap = ConstraintMap(model, cons, 0.002, min_margin=margin)
            q = q0 + rng.normal(size=(20_000, model.nq)) * rng.choice([0.02, 0.1, 0.3],
                                                                     size=(20_000, 1))
            inside = _assert_same(cmap, q)
            assert inside.any() and not inside.all(), (mode, margin, inside.mean())


@pytest.mark.parametrize("golden", GOLDEN, ids=[p.name for p in GOLDEN])
def test_kernel_decides_every_golden_edge_as_hexrun(golden: Path) -> None:
    cache = load(golden, check_points="all")
    step = float(cache.build["forest"]["check_step_rad"])
    compiled, reference = CompiledValidity(cache.cmap), NumpyValidity(cache.cmap)
    child = np.flatnonzero(cache.parent >= 0)
    for c in child:  # the stored edges: all valid
        a, b = cache.points[cache.parent[c]], cache.points[c]
        assert compiled.edge_valid(a, b, step) == reference.edge_valid(a, b, step)
        assert reference.edge_valid(a, b, step).valid
    # motions like those RRT proposes from every node, longer: both outcomes
    rng = np.random.default_rng(0)
    outcomes = []
    for a in np.repeat(cache.points, 12, axis=0):
        d = rng.normal(size=cache.nq)
        b = a + rng.uniform(0.01, 0.4) * d / np.linalg.norm(d)
        got, want = compiled.edge_valid(a, b, step), reference.edge_valid(a, b, step)
        assert got.valid == want.valid, (a.tolist(), b.tolist())
        assert got.states <= want.states  # it stops at the first invalid state
        outcomes.append(want.valid)
    assert 0.1 < np.mean(outcomes) < 0.9, np.mean(outcomes)


def test_validity_for_picks_the_kernel_and_says_so(robot: Robot) -> None:
    assert validity_for(robot.cmap).name == "numba"
    assert validity_for(robot.cmap, compiled=False).name == "numpy"
    assert validity_for(robot.cmap).state_valid(robot.q_nominal)


_CLI = "import sys\nfrom hexcache.cli import app\napp(sys.argv[1:], prog_name='hexcache')\n"
_NO_NUMBA = "import sys; sys.modules['numba'] = None\n" + _CLI  # as if numba were not installed


def test_build_without_numba_says_so_and_gives_the_same_forest(tmp_path: Path) -> None:
    args = [str(CONFIG), "--seeds", "4", "--nodes-per-tree", "30", "--jobs", "2", "--quiet"]
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    slow = subprocess.run([sys.executable, "-c", _NO_NUMBA, "build", *args, "--out",
                           str(tmp_path / "numpy.h5")], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=300)
    assert slow.returncode == 0, slow.stderr
    assert slow.stderr.strip().splitlines() == [SLOWER_NOTE]
    assert "Traceback" not in slow.stdout + slow.stderr
    fast = subprocess.run([sys.executable, "-c", _CLI, "build", *args, "--out",
                           str(tmp_path / "numba.h5")], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=300)
    assert fast.returncode == 0, fast.stderr
    assert SLOWER_NOTE not in fast.stderr
    with h5py.File(tmp_path / "numpy.h5") as a, h5py.File(tmp_path / "numba.h5") as b:
        for name in ("forest/points", "forest/parent", "forest/tree", "index/perm"):
            assert a[name][...].tobytes() == b[name][...].tobytes(), name


def test_hexrun_needs_no_numba(tmp_path: Path) -> None:
    """The robot side loads an artefact and checks states with numba blocked."""
    code = ("import sys; sys.modules['numba'] = None; sys.modules['dask'] = None\n"
            "from hexrun.artefact.reader import load\n"
            f"cache = load({str(GOLDEN[-1])!r}, check_points='all')\n"
            "assert cache.cmap.in_stable(cache.points).all()\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=120)
