"""Benchmark: the fixed cost of the support prediction and of the recovery's validity rule.

Run: ``python bench/support_cost.py [ARTEFACT] [--out FOLDER]``. Prints a table and writes
``support_cost.json`` (into ``artifacts/bench/`` by default). Issue 14, item 4:
``SupportPredictor.predict`` <= 50 us per call for batches of 1 to 32 configurations, and the
validity rule of one state as low as possible (aim 150 us); the cost per state of a batch of
1024 no worse than before.

Measured in one run, one core, medians of many repetitions (``_common.per_call_us``):

- ``reference``: one trivial numpy call (``np.add(a, b, out=c)`` on 3-element arrays), so that
  every figure can also be read as a number of such calls (the ``ratio`` entries);
- ``predict``: ``SupportPredictor.predict`` on n = 1, 2, 4, 8, 16, 32 and 1024 configurations
  near the gait cycle (``cycle_q`` plus Gaussian noise of 0.02 rad, seeded), per call and per
  state, for the cmap's predictor (margins computed: ``min_margin`` > 0, as the validity rule
  uses it) and for one without margins (as the stabiliser's ground model uses it);
- ``validity``: ``hexrun.recovery.validity`` for 1 state and for the 33 states of one edge:
  the first synthetic slip of bench/runtime.py (``hexsim.synthetic.slips``, seed 0) and the
  segment from it back to its pre-slip configuration.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _common import (
    ARTEFACT,
    OUT,
    ArtefactArg,
    OutOption,
    bench_app,
    machine,
    per_call_us,
    write_json,
)

import hexrun
from hexrun.artefact.reader import load
from hexrun.model.support import SupportPredictor
from hexrun.recovery import build_recovery_problem, validity
from hexsim.synthetic.slips import synthetic_slips

BATCHES = (1, 2, 4, 8, 16, 32, 1024)
REPEATS = 21


def _timed(fn: Any, n: int = 1) -> dict[str, float]:
    """per_call_us with enough calls for ~10 ms a repeat, plus the cost per state."""
    calls = 200 if n <= 32 else 4
    t = per_call_us(fn, calls, REPEATS)
    return {**t, "per_state_us": t["median_us"] / n}


def bench_predict(cache: Any, reference_us: float) -> dict[str, Any]:
    """predict per call at each batch size, with and without margins."""
    rng = np.random.default_rng(0)
    q = cache.cycle_q[rng.integers(0, len(cache.cycle_q), max(BATCHES))]
    q = q + rng.normal(0.0, 0.02, q.shape)
    tips, com = cache.model.tips_and_com(q)
    predictors = {
        "with_margin": cache.cmap.support,
        "without_margin": SupportPredictor(cache.model.n_legs, cache.cmap.support.contact_tol),
    }
    out: dict[str, Any] = {"min_margin_m": cache.cmap.support.min_margin,
                           "noise_rad": 0.02, "batches": list(BATCHES)}
    for name, sp in predictors.items():
        rows = {}
        for n in BATCHES:
            t = _timed(lambda sp=sp, n=n: sp.predict(tips[:n], com[:n]), n)
            rows[str(n)] = {**t, "ratio": t["median_us"] / reference_us}
        out[name] = rows
    return out


def bench_validity(cache: Any, reference_us: float) -> dict[str, Any]:
    """The validity rule for one state and for one edge of 33 states."""
    s0 = synthetic_slips(cache, 1, seed=0)[0]
    problem = build_recovery_problem(cache.cmap, s0.q, s0.roll, s0.pitch, s0.q_pre,
                                     check_step=cache.build["check_step_rad"])
    edge = np.linspace(s0.q, s0.q_pre, 33)
    out: dict[str, Any] = {"valid_of_33": int(validity(cache.cmap, problem, edge).sum())}
    for name, Q in (("1", edge[:1]), ("33", edge)):
        t = _timed(lambda Q=Q: validity(cache.cmap, problem, Q), len(Q))
        out[name] = {**t, "ratio": t["median_us"] / reference_us}
    return out


app = bench_app(__doc__)


@app.command()
def main(artefact: ArtefactArg = ARTEFACT, out: OutOption = OUT) -> dict[str, Any]:
    cache = load(artefact)
    a, b, c = np.ones(3), np.ones(3), np.empty(3)
    reference = per_call_us(lambda: np.add(a, b, out=c), 20_000, REPEATS)
    ref = reference["median_us"]
    predict = bench_predict(cache, ref)
    valid = bench_validity(cache, ref)
    print(f"reference: one trivial numpy call {ref:.2f} us")
    print(f"{'n':>6} {'predict, margins':>18} {'per state':>10} {'no margins':>12} {'ratio':>6}")
    for n in BATCHES:
        w, wo = predict["with_margin"][str(n)], predict["without_margin"][str(n)]
        print(f"{n:>6} {w['median_us']:>15.1f} us {w['per_state_us']:>7.2f} us "
              f"{wo['median_us']:>9.1f} us {w['ratio']:>6.0f}")
    for name in ("1", "33"):
        v = valid[name]
        print(f"validity, {name:>2} states: {v['median_us']:.1f} us ({v['ratio']:.0f} trivial "
              f"calls)")
    payload = {"machine": machine(), "artefact": str(artefact),
               "hexrun": str(Path(hexrun.__file__).resolve().parent),
               "reference_trivial_call": reference, "predict": predict, "validity": valid}
    path = write_json(out, "support_cost.json", payload)
    print(f"\nwrote {path}")
    return payload


if __name__ == "__main__":
    app()
