"""The compiled recovery validity rule decides exactly as hexrun's numpy code.

The reference is :func:`hexrun.recovery.problem.validity` itself, so a change of the rule
that :mod:`hexrun.kernels.recovery` does not follow fails here. Problems: detected synthetic
slips of the golden artefact to cycle samples and points of P, in every mode, with and
without a stability margin, the older files' least-tilted facet rule, and a start without a
resting support (rule (b) dropped: V decides, on the triple nearest to holding); states
spread around the segment start -> goal at several scales (about half valid). Edges: every
stored edge of the golden artefacts, under a recovery problem, by both paths. And the key
``kernels``: "compiled" without numba is one clear error, "auto" falls back to numpy.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexrun.artefact.reader import load
from hexrun.errors import ConfigError
from hexrun.model.constraints import ConstraintMap
from hexrun.recovery.checks import CompiledChecks, NumpyChecks, checks_for
from hexrun.recovery.problem import (
    RecoveryProblem,
    build_recovery_problem,
    edge_states,
    edge_steps,
    validity,
)
from hexsim.synthetic.slips import synthetic_slips

pytest.importorskip("numba", reason="the compiled kernels need numba (pip install '.[fast]')")

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = sorted((ROOT / "tests" / "data").glob("golden_v*.h5"))
LATEST = GOLDEN[-1]


def _variants(cmap: ConstraintMap) -> dict[str, ConstraintMap]:
    out = {mode: cmap.with_mode(mode) for mode in ("tips", "orientation", "both")}
    out["no-margin"] = cmap.with_margin(0.0)
    out["margin-0.03"] = cmap.with_margin(0.03)
    out["least-tilted"] = cmap.with_facet_rule(False)
    return out


def _problems(cache, cmap: ConstraintMap, n: int, seed: int) -> list[RecoveryProblem]:
    """Problems from detected slips to a cycle sample or a point of P, and one whose start
    has no resting support (a leg lifted far: rule (b) is not applied)."""
    rng = np.random.default_rng(seed)
    step = float(cache.build["forest"]["check_step_rad"])
    out = []
    for s in synthetic_slips(cache, n, seed=seed):
        goal = cache.points[rng.integers(cache.n_points)] if rng.random() < 0.5 else s.q_pre
        out.append(build_recovery_problem(cmap, s.q, s.roll, s.pitch, goal, check_step=step))
    for _ in range(200):  # an unsupported start, if one is near
        q = cache.cycle_q[rng.integers(len(cache.cycle_q))] + rng.normal(0, 0.4, cache.nq)
        q = np.clip(q, cache.model.lower, cache.model.upper)
        p = build_recovery_problem(cmap, q, 0.05, -0.05, cache.points[0], check_step=step)
        if not p.start_supported:
            out.append(p)
            break
    return out


def _states(problem: RecoveryProblem, n: int, rng: np.random.Generator) -> np.ndarray:
    t = rng.random((n, 1))
    scale = rng.choice([0.002, 0.01, 0.05, 0.2], size=(n, 1))
    Q = problem.start + t * (problem.goal - problem.start)
    Q += rng.normal(size=(n, problem.nq)) * scale
    Q[rng.random(n) < 0.02] = np.nan  # broken readings: never valid
    return Q


def _assert_same(cmap: ConstraintMap, problems: list[RecoveryProblem], per_problem: int,
                 seed: int) -> float:
    compiled = CompiledChecks(cmap)
    rng = np.random.default_rng(seed)
    valid = total = 0
    for p in problems:
        Q = _states(p, per_problem, rng)
        want, got = validity(cmap, p, Q), compiled.states(p, Q)
        differ = np.flatnonzero(want != got)
        assert differ.size == 0, (f"{differ.size} of {len(Q)} decisions differ, e.g. q = "
                                  f"{Q[differ[0]].tolist()} (numpy: {want[differ[0]]})")
        assert compiled.all_states(p, Q) == bool(want.all())
        assert compiled.all_states(p, Q[want]) or not want.any()
        valid += int(want.sum())
        total += len(Q)
    return valid / total


@pytest.mark.parametrize("variant", ["tips", "orientation", "both", "no-margin",
                                     "margin-0.03", "least-tilted"])
def test_compiled_rule_decides_as_numpy(variant: str) -> None:
    cache = load(LATEST)
    cmap = _variants(cache.cmap)[variant]
    problems = _problems(cache, cmap, 6, seed=1)
    assert any(not p.start_supported for p in problems)
    share = _assert_same(cmap, problems, 10_000 // len(problems) + 1, seed=2)
    assert 0.1 < share < 0.9, share  # both outcomes well represented


@pytest.mark.slow
def test_compiled_rule_decides_as_numpy_on_a_million_states() -> None:
    cache = load(LATEST)
    for variant, cmap in _variants(cache.cmap).items():
        problems = _problems(cache, cmap, 40, seed=3)
        n = 1_000_000 if variant == "both" else 100_000
        share = _assert_same(cmap, problems, n // len(problems) + 1, seed=4)
        assert 0.1 < share < 0.9, (variant, share)


def test_a_broken_measurement_makes_nothing_valid() -> None:
    cache = load(LATEST)
    s = synthetic_slips(cache, 1, seed=5)[0]
    p = build_recovery_problem(cache.cmap, s.q, float("nan"), s.pitch, s.q_pre,
                               check_step=0.01)
    Q = np.stack([s.q, s.q_pre])
    assert not validity(cache.cmap, p, Q).any()
    assert not CompiledChecks(cache.cmap).states(p, Q).any()


def _edge_alike(numpy_path: NumpyChecks, compiled: CompiledChecks, p: RecoveryProblem,
                a: np.ndarray, b: np.ndarray) -> bool:
    n = edge_steps(a, b, p.check_step)
    assert len(edge_states(a, b, p.check_step)) == n + 1
    want = numpy_path.edge(p, a, b, n)
    assert compiled.edge(p, a, b, n) == want, (a.tolist(), b.tolist())
    assert compiled.all_states(p, edge_states(a, b, p.check_step)) == want
    return want


@pytest.mark.parametrize("golden", GOLDEN, ids=[p.name for p in GOLDEN])
def test_every_golden_edge_is_decided_alike(golden: Path) -> None:
    """Every stored edge under recovery problems from slips, and from the edge's own start,
    by the numpy path (its states from edge_states) and by the compiled edge kernel (its own
    states); then motions like those RRT-Connect proposes from every node, longer (both
    outcomes)."""
    cache = load(golden, check_points="all")
    step = float(cache.build["forest"]["check_step_rad"])
    slips = synthetic_slips(cache, 8, seed=6)
    numpy_path, compiled = NumpyChecks(cache.cmap), CompiledChecks(cache.cmap)
    for i, child in enumerate(np.flatnonzero(cache.parent >= 0)):
        a, b = cache.points[cache.parent[child]], cache.points[child]
        s = slips[i % len(slips)]
        for start in (s.q, a):
            p = build_recovery_problem(cache.cmap, start, s.roll, s.pitch, b, check_step=step)
            _edge_alike(numpy_path, compiled, p, a, b)
    rng = np.random.default_rng(7)
    outcomes = []
    for i, a in enumerate(np.repeat(cache.points, 6, axis=0)):
        s = slips[i % len(slips)]
        d = rng.normal(size=cache.nq)
        b = a + rng.uniform(0.01, 0.6) * d / np.linalg.norm(d)
        p = build_recovery_problem(cache.cmap, s.q, s.roll, s.pitch, b, check_step=step)
        outcomes.append(_edge_alike(numpy_path, compiled, p, a, b))
    assert 0.1 < np.mean(outcomes) < 0.9, np.mean(outcomes)


def test_the_key_picks_the_path() -> None:
    cache = load(LATEST)
    assert checks_for(cache.cmap, "compiled").name == "compiled"
    assert checks_for(cache.cmap, "auto").name == "compiled"
    assert checks_for(cache.cmap, "numpy").name == "numpy"
    with pytest.raises(ConfigError, match=r"runtime\.kernels"):
        checks_for(cache.cmap, "fast")


def test_without_numba_auto_is_numpy_and_compiled_is_one_clear_error() -> None:
    code = ("import sys; sys.modules['numba'] = None\n"
            "from hexrun.artefact.reader import load\n"
            "from hexrun.errors import ConfigError\n"
            "from hexrun.recovery.checks import checks_for\n"
            f"cache = load({str(LATEST)!r})\n"
            "print(checks_for(cache.cmap, 'auto').name)\n"
            "try:\n    checks_for(cache.cmap, 'compiled')\n"
            "except ConfigError as exc:\n    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True).stdout.splitlines()
    assert out[0] == "numpy"
    assert out[1].startswith("config key 'runtime.kernels': 'compiled'; expected numba")
