"""``hexcache build --scheduler``: the forest grown on a real Dask cluster.

The cluster tests need a running scheduler with workers: HEXSTAB_DASK_SCHEDULER names it
(``.ci/run`` starts ``dask scheduler`` and ``dask worker`` processes on localhost and sets it).
Without it they skip, except under CI (CI=true), where a missing cluster is a failure.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from hexcache.build import build_cache
from hexcache.cli import app
from hexcache.execute.cluster import ClusterError, ClusterExecutor
from hexrun.config import load_config

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"
SCHEDULER = os.environ.get("HEXSTAB_DASK_SCHEDULER", "")
NO_CLUSTER = ("no Dask cluster: set HEXSTAB_DASK_SCHEDULER=tcp://HOST:PORT to a scheduler "
              "with workers (.ci/run starts one on localhost)")
# run-dependent provenance: when, how long, on which executor
PROVENANCE = {"created_utc", "forest_seconds", "executor", "jobs", "validity_checks"}


@pytest.fixture(scope="module")
def scheduler() -> str:
    if not SCHEDULER:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must run the cluster tests; {NO_CLUSTER}")
        pytest.skip(NO_CLUSTER)
    pytest.importorskip("distributed", reason="the cluster extra: pip install '.[cluster]'")
    return SCHEDULER


def _same_artefact(a: Path, b: Path) -> None:
    """Every dataset byte for byte, every attribute equal but the run's provenance."""
    import json

    with h5py.File(a) as fa, h5py.File(b) as fb:
        names: list[str] = []
        fa.visit(names.append)
        other: list[str] = []
        fb.visit(other.append)
        assert names == other
        for name in names:
            x, y = fa[name], fb[name]
            if isinstance(x, h5py.Dataset):
                assert x.dtype == y.dtype and x[()].tobytes() == y[()].tobytes(), name
            for key in set(x.attrs) | set(y.attrs):
                assert key in x.attrs and key in y.attrs, (name, key)
                assert np.array_equal(x.attrs[key], y.attrs[key]), (name, key)
        assert set(fa.attrs) == set(fb.attrs)
        for key in fa.attrs:
            va, vb = fa.attrs[key], fb.attrs[key]
            if key == "build_json":
                ja, jb = json.loads(va), json.loads(vb)
                for k in PROVENANCE:
                    ja.pop(k, None), jb.pop(k, None)
                assert ja == jb
            elif key not in PROVENANCE:
                assert np.array_equal(va, vb), key


ARGS = ["--seeds", "12", "--nodes-per-tree", "1000", "--quiet"]  # 3 groups of 4 trees


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("local") / "jobs1.h5"
    result = CliRunner().invoke(app, ["build", str(CONFIG), "--out", str(out), *ARGS,
                                      "--jobs", "1"])
    assert result.exit_code == 0, result.output
    return out


def test_a_cluster_build_is_bit_identical_to_jobs_1(scheduler: str, local: Path,
                                                    tmp_path: Path) -> None:
    out = tmp_path / "cluster.h5"
    result = CliRunner().invoke(app, ["build", str(CONFIG), "--out", str(out), *ARGS,
                                      "--scheduler", scheduler])
    assert result.exit_code == 0, result.output
    assert "built 12,000 points in 12 trees" in result.output
    _same_artefact(local, out)


def test_a_worker_killed_mid_build_gets_its_task_retried(scheduler: str, local: Path,
                                                         tmp_path: Path) -> None:
    """SIGKILL to a Dask worker process while it grows a group: the scheduler gives the
    task to another worker (the nanny restarts the killed one) and the artefact is still
    bit-identical to --jobs 1."""
    from distributed import Client

    out = tmp_path / "killed.h5"
    done: list[int] = []
    errors: list[BaseException] = []

    def build() -> None:
        try:
            build_cache(load_config(CONFIG), out, seeds=12, nodes_per_tree=1000,
                        scheduler=scheduler, progress=lambda d, *_: done.append(d))
        except BaseException as exc:  # reported by the test thread
            errors.append(exc)

    with Client(scheduler, timeout=20, set_as_default=False) as client:
        client.wait_for_workers(2, timeout=60)
        n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
        pids = client.run(os.getpid)  # worker address -> process id
        thread = threading.Thread(target=build)
        thread.start()
        victim = None
        deadline = time.monotonic() + 60
        while victim is None and time.monotonic() < deadline and thread.is_alive():
            busy = {w: keys for w, keys in client.processing().items()
                    if any(str(k).startswith("hexcache-") for k in keys)}
            if busy:
                time.sleep(0.2)  # well into the task (a group takes about a second)
                still = client.processing()
                victim = next((w for w in busy if still.get(w)), None)
            else:
                time.sleep(0.02)
        assert victim is not None, "no worker ran a task of the build"
        killed_during = len(done)
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=300)
        assert not thread.is_alive() and not errors, errors
        assert killed_during < 12  # the kill hit the build while trees were missing
        client.wait_for_workers(n_workers, timeout=60)  # the nanny restarted it
        assert pids[victim] not in client.run(os.getpid).values()
    _same_artefact(local, out)


def test_an_unreachable_scheduler_is_one_clear_error() -> None:
    pytest.importorskip("distributed", reason="the cluster extra: pip install '.[cluster]'")
    with pytest.raises(ClusterError, match=r"cannot reach the Dask scheduler at 'tcp://127\."
                       r"0\.0\.1:9'"), ClusterExecutor("tcp://127.0.0.1:9", timeout=1.0):
        pass
    with pytest.raises(ClusterError, match="cannot reach"), ClusterExecutor("nonsense::",
                                                                            timeout=1.0):
        pass


def test_without_distributed_the_cli_says_what_to_install(tmp_path: Path) -> None:
    code = ("import sys; sys.modules['distributed'] = None\n"
            "from hexcache.cli import app\napp(sys.argv[1:], prog_name='hexcache')\n")
    out = tmp_path / "never.h5"
    proc = subprocess.run([sys.executable, "-c", code, "build", str(CONFIG), "--out", str(out),
                           "--seeds", "2", "--nodes-per-tree", "10", "--quiet",
                           "--scheduler", "tcp://127.0.0.1:9"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        "error: --scheduler needs Dask distributed: pip install 'hexstab[cluster]'; "
        "nothing was written"]
    assert not out.exists()


def test_experiment_runs_on_the_cluster_as_locally(scheduler: str, tmp_path: Path) -> None:
    """``hexcache experiment --scheduler``: the same runs, and without stabiliser the same
    rows and traces as local processes, bit for bit. With the stabiliser a run depends on
    how much of the planner's wall-time budget the machine's load leaves (issue 12, item 5:
    reproducible plans): two local runs differ too, so only their shape is compared."""
    pytest.importorskip("mujoco")
    from hexcache.execute.experiment_tasks import runs_on_cluster
    from hexsim.experiment import Protocol
    from hexsim.experiment.run.protocol import make_setup, run_protocol

    cache = tmp_path / "cache.h5"
    build_cache(load_config(CONFIG), cache, seeds=12, nodes_per_tree=200, jobs=2)
    setup = make_setup(CONFIG, cache)  # the config's world, its plate scenario
    protocol = Protocol(legs=("rr",), trials=1, conditions=("none", "both"), plain_walk=False,
                        jobs=2, scenario=setup.scenario, timing=setup.timing)
    local = run_protocol(setup, protocol)
    remote = run_protocol(setup, protocol, map_runs=runs_on_cluster(scheduler))
    assert [o.trial for o in local.outcomes] == [o.trial for o in remote.outcomes]
    timings = {"wall_s", "compute_s", "plan_time_mean_s", "plan_time_max_s"}  # host time
    for a, b in zip(local.outcomes, remote.outcomes, strict=True):
        assert a.row.keys() == b.row.keys() and a.traces.keys() == b.traces.keys()
        if a.trial.condition != "none":
            continue
        for key in a.row.keys() - timings:  # everything simulated: equal, NaN where NaN
            x, y = a.row[key], b.row[key]
            assert x == y or (x != x and y != y), (a.trial.label, key, x, y)
        for name in a.traces:
            assert np.array_equal(a.traces[name], b.traces[name]), (a.trial.label, name)
    assert remote.frames.keys() == local.frames.keys()


def test_cli_experiment_on_the_cluster(scheduler: str, tmp_path: Path,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("mujoco")
    monkeypatch.setenv("MUJOCO_GL", "egl")
    out = tmp_path / "exp"
    result = CliRunner().invoke(app, ["experiment", str(CONFIG), "--out", str(out), "--legs",
                                      "rr", "--conditions", "none", "--trials", "2",
                                      "--scheduler", scheduler])
    assert result.exit_code == 0, result.output
    assert "2 runs in" in result.output
    assert (out / "runs.csv").read_text(encoding="utf-8").count("\nrr,") == 2
