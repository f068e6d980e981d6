"""The compiled step of the tracker's pair monitor gives the numpy code's bits.

Two trackers on one artefact's cycle, one per path (``kernels`` "numpy", the reference, and
"compiled"), are fed the same joint stream: the cycle at its pace with encoder noise, feet
sliding at random speeds (so that pairs go over both limits and the blame runs), the body
moving over its feet, and resets (with and without a resume's sample). Every verdict must be
equal, its travel and speed to the bit, for the default rate fit and longer ones.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexrun.artefact.reader import load
from hexrun.cycle import cycle_sample_dt
from hexrun.detect.tracker import CycleTracker
from hexrun.errors import KinematicsError

pytest.importorskip("numba", reason="the compiled kernels need numba (pip install '.[fast]')")

GOLDEN = sorted((Path(__file__).resolve().parent / "data").glob("golden_v*.h5"))[-1]
DT = 1 / 35  # joint sample period [s]


def _stream(cache, seconds: float, seed: int) -> list[tuple[float, np.ndarray, bool]]:
    """(t, q, reset before it) of a walk with slips: every ~1.5 s one foot slides for a
    while at 0.05-1 m/s, or all feet move alike (the body over its feet)."""
    rng = np.random.default_rng(seed)
    dt_cycle = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    n, out = len(cache.cycle_q), []
    shift, legs, velocity = np.zeros(3), [], np.zeros(3)
    for k in range(int(seconds / DT)):
        t = k * DT
        i = round(t / dt_cycle) % n
        if rng.random() < 1 / 50:  # a new event
            shift = np.zeros(3)
            legs = [int(rng.integers(cache.model.n_legs))] if rng.random() < 0.7 \
                else list(range(cache.model.n_legs))
            velocity = rng.normal(size=3) * rng.uniform(0.05, 1.0) * np.array([1, 1, 0.2])
        if rng.random() < 1 / 30:
            shift, legs = np.zeros(3), []
        shift = shift + velocity * DT
        q = cache.cycle_q[i]
        if legs:
            tips = cache.model.tips_in_body(q)
            tips[legs] += np.clip(shift, -0.06, 0.06)
            try:
                q = cache.model.solve_ik(tips, q)
            except KinematicsError:  # out of reach: the event is over
                shift, legs = np.zeros(3), []
        q = q + rng.normal(0.0, 0.002, cache.nq)
        out.append((t, q, rng.random() < 1 / 200))
    return out


@pytest.mark.parametrize("rate_samples", [3, 5])
def test_the_compiled_pair_step_gives_the_numpy_bits(rate_samples: int) -> None:
    cache = load(GOLDEN)
    args = {"travel_limit": 0.02, "speed_limit": 0.25, "rate_samples": rate_samples,
            "arm_samples": 5, "contact_tol": 0.001,
            "sample_dt": cycle_sample_dt(cache.cycle_time, cache.cycle_period)}
    reference = CycleTracker(cache.model, cache.cycle_q, kernels="numpy", **args)
    compiled = CycleTracker(cache.model, cache.cycle_q, kernels="compiled", **args)
    assert compiled.pairs._step is not None and reference.pairs._step is None
    slipping = judged = 0
    for k, (t, q, reset) in enumerate(_stream(cache, 60.0, seed=rate_samples)):
        if reset:
            start = None if k % 2 else k % len(cache.cycle_q)
            reference.reset(start, t + 0.1)
            compiled.reset(start, t + 0.1)
        want, got = reference.update(t, q), compiled.update(t, q)
        assert (got.slipping, got.legs, got.phase_index, got.armed) == \
            (want.slipping, want.legs, want.phase_index, want.armed), t
        assert got.travel.tobytes() == want.travel.tobytes(), t
        assert got.speed.tobytes() == want.speed.tobytes(), t
        slipping += want.slipping
        judged += bool(want.travel.any())
    assert slipping > 20 and judged > 500, (slipping, judged)  # both limits were exercised
