"""The robot's load (``load(path, forest=False)``) reads what the runtime uses and no more.

It gives the same points, index, cycle and constraints as the full load, a stabiliser built
on it decides as one built on the full load, it still refuses a damaged point cloud, and it
neither reads nor hashes the forest's structure (damage there is left to the full load,
which ``hexcache inspect`` does).
"""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest

from hexrun import Kind, Stabiliser, load_runtime_config
from hexrun.artefact import schema as S  # noqa: N812 - the shared name table
from hexrun.artefact.reader import load
from hexrun.errors import ArtefactIntegrityError, ArtefactValueError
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


def test_a_stabiliser_on_the_robot_load_decides_as_on_the_full_load(
        runtime_artefact: Path) -> None:
    # planning bounded by its iterations, not the wall time, so a loaded host plans as an
    # idle one (the 50 ms cap fired in one of the two runs under a load of 8)
    config = replace(load_runtime_config(ROOT / "configs" / "phantomx_tripod.toml"),
                     plan_budget=60.0)
    runs = []
    for forest in (True, False):
        cache = load(runtime_artefact, forest=forest)
        slip = synthetic_slips(cache, 1, seed=3)[0]
        stab = Stabiliser(cache, config)
        decisions = []
        n = len(cache.cycle_q)
        for k in range(70):  # two seconds of the cycle, then the slip
            t = k / 35
            stab.on_imu(t - 0.001, (1.0, 0.0, 0.0, 0.0))
            decisions.append(stab.on_joints(t, cache.cycle_q[k * 3 % n]))
        stab.on_imu_roll_pitch(2.0 - 0.001, slip.roll, slip.pitch)
        decisions.append(stab.on_joints(2.0, slip.q))
        stab.close()
        runs.append([(d.kind, None if d.path is None else d.path.tobytes()) for d in decisions])
    assert runs[0] == runs[1]
    assert runs[0][-1][0] is Kind.RECOVER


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
