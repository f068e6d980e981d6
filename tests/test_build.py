"""hexcache build / inspect end to end through the CLI, on a small real forest."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from hexcache.build import inspect as inspection
from hexcache.build import seed_indices
from hexcache.build.cycle_file import read_cycle, write_cycle
from hexcache.build.writer import dataset_sha256
from hexcache.cli import app
from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.cycle import Cycle
from hexrun.index import KDIndex
from hexrun.model.robot import build_robot

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"
SMALL = ["--seeds", "4", "--nodes-per-tree", "25", "--quiet"]


def _overwrite(f: h5py.File, name: str, data: np.ndarray) -> None:
    f[name][...] = data
    f[name].attrs["sha256"] = dataset_sha256(data, f[name].dtype)


def run(*args: str) -> object:
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("build") / "small.h5"
    result = run("build", CONFIG, "--out", out, *SMALL, "--jobs", "2")
    assert result.exit_code == 0, result.output
    assert "built 100 points in 4 trees" in result.output
    return out


def test_build_writes_a_forest_inside_m_stable_rooted_at_the_seeds(built: Path) -> None:
    cache = load(built, check_points="all")
    assert cache.n_points == 100 and cache.n_trees == 4
    assert np.bincount(cache.tree).tolist() == [25, 25, 25, 25]
    assert cache.cmap.in_stable(cache.points).all()
    roots = np.flatnonzero(cache.parent < 0)
    assert np.array_equal(cache.points[roots], cache.cycle_q[cache.seed_index])
    assert np.allclose(cache.seed_phase, [0.0, 0.25, 0.5, 0.75])
    # parents come first within a tree and depth counts the edges
    child = np.flatnonzero(cache.parent >= 0)
    assert np.all(cache.parent[child] < child)
    assert np.array_equal(cache.depth[child], cache.depth[cache.parent[child]] + 1)


def test_config_json_records_the_command_line_overrides(built: Path, tmp_path: Path) -> None:
    """The config file says 48 seeds x 500 nodes and mode both; the command line built 4 x 25
    (issue 12, item 6): config_json says what was built, as build_json does."""
    cache = load(built)
    assert (cache.config["build"]["seeds"], cache.config["build"]["nodes_per_tree"]) == (4, 25)
    assert cache.build["seeds"] == 4 and cache.build["nodes_per_tree"] == 25
    out = tmp_path / "tips.h5"
    assert run("build", CONFIG, "--out", out, *SMALL, "--mode", "tips", "--seed", "7"
               ).exit_code == 0
    tips = load(out)
    assert tips.config["constraints"]["mode"] == tips.constraints.mode == "tips"
    assert tips.config["build"]["seed"] == 7 == tips.build["seed"]


def test_build_is_deterministic_whatever_the_number_of_jobs(built: Path, tmp_path: Path) -> None:
    out = tmp_path / "j1.h5"
    assert run("build", CONFIG, "--out", out, *SMALL, "--jobs", "1").exit_code == 0
    a, b = load(built), load(out)
    assert np.array_equal(a.points, b.points)
    assert np.array_equal(a.parent, b.parent)
    other = tmp_path / "seed2.h5"
    assert run("build", CONFIG, "--out", other, *SMALL, "--seed", "2").exit_code == 0
    assert not np.array_equal(load(other).points, a.points)


def test_inspect_summarises_and_verifies(built: Path, tmp_path: Path) -> None:
    png = tmp_path / "cloud.png"
    result = run("inspect", built, "--verify", "--plot", png)
    assert result.exit_code == 0, result.output
    assert "100 in 4 trees" in result.output
    assert "verify: OK" in result.output
    assert png.stat().st_size > 10_000


def test_inspect_verify_reports_a_point_outside_m_stable(built: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.h5"
    bad.write_bytes(built.read_bytes())
    with h5py.File(bad, "r+") as f:  # consistent (index and checksums redone), one bad point
        pts = f["forest/points"][...]
        pts[7, 1] += 0.6  # lift a femur far out of its cuboid
        _overwrite(f, "forest/points", pts)
        for name, arr in KDIndex.build(pts, int(f["index"].attrs["leaf_size"])).to_arrays().items():
            _overwrite(f, f"index/{name}", arr)
    result = run("inspect", bad, "--verify")  # the load's sample check already refuses it
    assert result.exit_code == 1
    assert "point 7" in result.output and "outside its inner cuboid" in result.output
    problems = inspection.verify(bad)  # verify re-checks every point from the file alone
    assert any("1 points outside M_stable" in p for p in problems), problems


def test_inspect_verify_checks_every_resting_facet(built: Path, tmp_path: Path) -> None:
    """A point in M_stable on its least tilted facet only is reported (issue 12, item 1)."""
    cache = load(built)
    rng = np.random.default_rng(3)
    near = cache.cycle_q[rng.integers(0, len(cache.cycle_q), 4000)] + rng.normal(0, 0.03,
                                                                                 (4000, 18))
    sneaky = near[cache.cmap.with_facet_rule(False).in_stable(near) & ~cache.cmap.in_stable(near)]
    assert len(sneaky) > 0
    bad = tmp_path / "bad.h5"
    bad.write_bytes(built.read_bytes())
    with h5py.File(bad, "r+") as f:
        pts = f["forest/points"][...]
        pts[7] = sneaky[0]
        _overwrite(f, "forest/points", pts)
        for name, arr in KDIndex.build(pts, int(f["index"].attrs["leaf_size"])).to_arrays().items():
            _overwrite(f, f"index/{name}", arr)
    problems = inspection.verify(bad)
    assert any("1 points outside M_stable" in p and "resting facets" in p for p in problems), \
        problems
    assert run("inspect", bad, "--verify").exit_code == 1


def test_inspect_verify_reports_an_edge_leaving_m_stable(built: Path, tmp_path: Path) -> None:
    """Both ends of an edge in M_stable, a state between them outside (issue 12, item 8)."""
    cache = load(built)
    leaves = np.setdiff1d(np.flatnonzero(cache.parent >= 0), cache.parent)
    step = cache.check_step
    found = None
    for i in leaves:  # a leaf moved to another point of P: a long edge that leaves M_stable
        a = cache.points[cache.parent[i]]
        for b in cache.points[np.argsort(-np.linalg.norm(cache.points - a, axis=1))[:20]]:
            n = int(np.ceil(np.linalg.norm(b - a) / step))
            inner = a + (np.arange(1, n) / n)[:, None] * (b - a)
            if not cache.cmap.in_stable(inner).all():
                found = (int(i), b)
                break
        if found:
            break
    assert found is not None
    bad = tmp_path / "bad_edge.h5"
    bad.write_bytes(built.read_bytes())
    with h5py.File(bad, "r+") as f:
        pts = f["forest/points"][...]
        pts[found[0]] = found[1]
        _overwrite(f, "forest/points", pts)
        for name, arr in KDIndex.build(pts, int(f["index"].attrs["leaf_size"])).to_arrays().items():
            _overwrite(f, f"index/{name}", arr)
    problems = inspection.verify(bad)
    assert len(problems) == 1, problems  # every point is fine; one edge is not
    assert "1 edges leave M_stable between checked states" in problems[0], problems
    result = run("inspect", bad, "--verify")
    assert result.exit_code == 1 and "edges leave M_stable" in result.output


def test_build_from_a_cycle_file(tmp_path: Path) -> None:
    cycle_file = tmp_path / "cycle.csv"
    assert run("record-cycle", CONFIG, "--out", cycle_file, "--samples", "64").exit_code == 0
    out = tmp_path / "from_file.h5"
    result = run("build", CONFIG, "--out", out, "--cycle", cycle_file, *SMALL)
    assert result.exit_code == 0, result.output
    assert len(load(out).cycle_phase) == 64


def test_cycle_leaving_m_stable_fails_cleanly(tmp_path: Path) -> None:
    config = load_config(CONFIG)
    robot = build_robot(config)
    q = np.tile(robot.q_nominal, (16, 1))
    q[5, 1] += 0.6  # one sample with a lifted femur: far outside its cuboid
    cycle = Cycle(np.arange(16) / 16, np.arange(16) / 16, q, robot.model.joint_names, 1.0)
    path = write_cycle(tmp_path / "bad_cycle.csv", cycle)
    out = tmp_path / "never.h5"
    result = run("build", CONFIG, "--out", out, "--cycle", path, *SMALL)
    assert result.exit_code == 1
    assert "M_stable" in result.output
    assert not out.exists() and list(tmp_path.glob("*.h5*")) == []


@pytest.mark.parametrize("case", ["parent_is_a_file", "output_is_a_folder",
                                  "unreadable_cycle", "bad_config"])
def test_bad_inputs_give_one_line_and_no_file(case: str, tmp_path: Path) -> None:
    out = tmp_path / "out.h5"
    args = ["build", CONFIG, "--out", out, *SMALL]
    if case == "parent_is_a_file":  # works as root too, unlike a read-only folder
        blocker = tmp_path / "blocker"
        blocker.write_text("")
        args[3] = blocker / "out.h5"
    elif case == "output_is_a_folder":
        out.mkdir()
    elif case == "unreadable_cycle":
        args += ["--cycle", tmp_path / "missing.csv"]
    elif case == "bad_config":
        bad = tmp_path / "bad.toml"
        bad.write_text(CONFIG.read_text().replace("seeds = 48", "seeds = -3"))
        (tmp_path / "phantomx_long_tibia.urdf").write_text(
            (CONFIG.parent / "phantomx_long_tibia.urdf").read_text())
        args[1] = bad
    result = run(*args)
    assert result.exit_code == 1
    assert result.output.startswith("error: ") and result.output.count("\n") == 1
    assert not out.is_file()
    assert list(tmp_path.rglob("*.tmp*")) == []


def test_seed_indices_are_uniform_in_phase() -> None:
    phase = np.arange(400) / 400
    assert seed_indices(phase, 4).tolist() == [0, 100, 200, 300]
    uneven = np.sort(np.random.default_rng(0).uniform(0, 1, 50))
    idx = seed_indices(uneven, 5)
    assert len(set(idx.tolist())) == 5


def test_read_cycle_roundtrip_used_by_build(tmp_path: Path) -> None:
    config = load_config(CONFIG)
    robot = build_robot(config)
    path = tmp_path / "c.csv"
    assert run("record-cycle", CONFIG, "--out", path, "--samples", "32").exit_code == 0
    assert read_cycle(path, robot.model.joint_names).q.shape == (32, 18)
