"""The robot's load (``load(path, forest=False)``) reads what the runtime uses and no more.

It gives the same points, index, cycle and constraints as the full load, a stabiliser built
on it decides as one built on the full load, it still refuses a damaged point cloud, and it
neither reads nor hashes the forest's structure (damage there is left to the full load,
which ``hexcache inspect`` does).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest

from hexrun import Kind, Stabiliser, load_runtime_config
from hexrun.artefact import schema as S  # noqa: N812 - the shared name table
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.errors import ArtefactIntegrityError, ArtefactValueError, HexstabError
from hexsim.synthetic.slips import synthetic_slips

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = sorted((ROOT / "tests" / "data").glob("golden_v*.h5"))


@pytest.mark.parametrize("golden", GOLDEN, ids=[p.name for p in GOLDEN])
def test_the_robot_load_holds_what_the_runtime_uses(golden: Path) -> None:
    full, robot = load(golden), load(golden, forest=False)
    assert full.has_forest and not robot.has_forest
    assert robot.tree is None and robot.parent is None and robot.depth is None
    for name in ("points", "cycle_q", "cycle_phase", "cycle_time", "seed_index"):
        assert getattr(robot, name).tobytes() == getattr(full, name).tobytes(), name
    assert robot.check_step == full.check_step and robot.notes == full.notes
    x = full.points[3] + 0.01
    assert np.array_equal(robot.index.query_radius(x, 0.2), full.index.query_radius(x, 0.2))


def _decisions(cache: StableCache, q_slip: np.ndarray, roll: float, pitch: float) -> list:
    """Two seconds of the cycle, then the slip: every decision's kind and path, and the
    attempts' events (their times left out)."""
    # planning bounded by its iterations, not the wall time, so that a loaded host plans as
    # an idle one (the 50 ms cap fired in one of two runs under a load of 8)
    config = replace(load_runtime_config(ROOT / "configs" / "phantomx_tripod.toml"),
                     plan_budget=60.0)
    stab = Stabiliser(cache, config)
    decisions = []
    n = len(cache.cycle_q)
    for k in range(70):
        t = k / 35
        stab.on_imu(t - 0.001, (1.0, 0.0, 0.0, 0.0))
        decisions.append(stab.on_joints(t, cache.cycle_q[k * 3 % n]))
    stab.on_imu_roll_pitch(2.0 - 0.001, roll, pitch)
    decisions.append(stab.on_joints(2.0, q_slip))
    t = 2.0
    while decisions[-1].kind is not Kind.RECOVER and t < 2.5:  # the IMU's turn
        t += 0.01
        decisions.append(stab.on_imu_roll_pitch(t, roll, pitch))
    skip = {"plan_time_s", "call_time_s", "t"}
    events = [{k: v for k, v in e.items() if k not in skip} for e in stab.log.of("attempt")]
    stab.close()
    return [(d.kind, d.reason, None if d.path is None else d.path.tobytes())
            for d in decisions] + events


def _readme_slip(cache: StableCache) -> np.ndarray:
    """The README's and tutorial's slip: at cycle sample 0 the front-left foot 45 mm forward
    and 45 mm left in B, the body level."""
    q = cache.cycle_q[0].copy()
    tips = cache.model.tips_in_body(q)
    tips[0] += (0.045, 0.045, 0.0)
    return cache.model.solve_ik(tips, q)


SLIPS = ("readme", "synthetic_3", "synthetic_11")
_RUN = """
import json, sys
sys.path.insert(0, sys.argv[3])
import test_robot_load as T
from hexrun.artefact.reader import load
cache = load(sys.argv[1], forest=sys.argv[2] == "full")
print(json.dumps([T.slip_decisions(cache, slip) for slip in T.SLIPS]))
"""


def slip_decisions(cache: StableCache, slip: str) -> list:
    """:func:`_decisions` for a slip of :data:`SLIPS`, as JSON values."""
    if slip == "readme":
        q, roll, pitch = _readme_slip(cache), 0.0, 0.0
    else:
        s = synthetic_slips(cache, 1, seed=int(slip.split("_")[1]))[0]
        q, roll, pitch = s.q, s.roll, s.pitch
    return [[r[0].value, r[1], None if r[2] is None else r[2].hex()] if isinstance(r, tuple)
            else r for r in _decisions(cache, q, roll, pitch)]


def test_a_stabiliser_on_the_robot_load_decides_as_on_the_full_load(
        runtime_artefact: Path) -> None:
    """The README's slip and two synthetic ones, each load in a fresh process (OMPL's
    random state is the process's): the same decisions, paths and attempt events (states
    checked included) to the byte."""
    runs = []
    for forest in ("full", "robot"):
        out = subprocess.run([sys.executable, "-c", _RUN, str(runtime_artefact), forest,
                              str(ROOT / "tests")], capture_output=True, text=True,
                             check=True, timeout=600)
        runs.append(json.loads(out.stdout))
    assert runs[0] == runs[1]
    for decisions in runs[0]:
        kinds = [r[0] for r in decisions if isinstance(r, list)]
        assert kinds[-1] == Kind.RECOVER.value
        assert any(isinstance(r, dict) and r["status"] == "solved" for r in decisions)


def test_the_robot_load_index_answers_as_the_full_one_and_holds_no_stored_arrays() -> None:
    full, robot = load(GOLDEN[-1]), load(GOLDEN[-1], forest=False)
    rng = np.random.default_rng(5)
    for i in rng.integers(0, full.n_points, 40):
        x = full.points[i] + rng.normal(0.0, 0.05, full.nq)
        for r in (0.05, 0.2, 0.5):
            assert np.array_equal(robot.index.query_radius(x, r), full.index.query_radius(x, r))
        region = robot.index.region(x, 0.6)
        assert np.array_equal(robot.index.query_radius(x, 0.2, region),
                              full.index.query_radius(x, 0.2))
    assert robot.index.stats() == full.index.stats()
    assert full.index.to_arrays()
    with pytest.raises(HexstabError, match="load the artefact in full"):
        robot.index.to_arrays()


def _edited(golden: Path, tmp_path: Path, name: str) -> Path:
    path = tmp_path / f"edited_{name.replace('/', '_')}.h5"
    shutil.copyfile(golden, path)
    with h5py.File(path, "r+") as f:  # the data changes, its sha256 attribute does not
        ds = f[name]
        first = ds[(0,) * ds.ndim]
        ds[(0,) * ds.ndim] = first + 1
    return path


def test_damage_to_the_points_is_refused_and_to_the_structure_left_to_the_full_load(
        tmp_path: Path) -> None:
    golden = GOLDEN[-1]
    points = _edited(golden, tmp_path, S.D_POINTS)
    for forest in (True, False):
        with pytest.raises(ArtefactIntegrityError, match="sha256"):
            load(points, forest=forest)
    parent = _edited(golden, tmp_path, S.D_PARENT)
    with pytest.raises(ArtefactIntegrityError, match="sha256"):
        load(parent)
    assert load(parent, forest=False).n_points == load(golden).n_points


def test_a_cache_has_all_of_the_structure_or_none() -> None:
    full = load(GOLDEN[-1])
    fields = {name: getattr(full, name) for name in full.__dataclass_fields__}
    with pytest.raises(ArtefactValueError, match="all given or all None"):
        type(full)(**{**fields, "tree": None})
