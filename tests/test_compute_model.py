"""The modelled board's time (hexsim.control.compute) and hexrun's injectable planning clock
(hexrun.recovery.clock): the config's costs are the committed measurement's, the draws are
seeded and follow the measured spread, the cap fires at the modelled time and the stabiliser
holds as it does for any attempt without a path in time, the default clock leaves the
tutorial's slip as it was, and a closed-loop episode under the work model gives the same
bits on a loaded machine."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from hexrun import Kind, Stabiliser, load, load_runtime_config
from hexrun.artefact.cache import StableCache
from hexrun.config import HexstabConfig
from hexrun.errors import ConfigError
from hexsim.control.compute import SPREAD_LEVELS, SPREADS, BoardTime, ComputeModel
from hexsim.experiment.settings import world_from_config

REPO = Path(__file__).resolve().parents[1]
LEVEL = (1.0, 0.0, 0.0, 0.0)
US_KEYS = {"joint_call": "joint_call_us", "imu_call": "imu_call_us", "attempt": "attempt_us",
           "per_state": "state_us"}

# docs/tutorial.md's slip: one second of walking, then the lf foot 64 mm outwards. Prints the
# decisions (kind, reason, path and times as hex) and the attempt events without their times.
TUTORIAL = """
import json, sys
import hexrun
from hexsim.control.compute import BoardTime, ComputeModel
cache = hexrun.load(sys.argv[1])
config = hexrun.load_runtime_config(sys.argv[2])
board = BoardTime(ComputeModel(scale=0.0), 0) if sys.argv[3] == "board" else None
stab = hexrun.Stabiliser(cache, config, **({} if board is None else {"clock": board}))
level = (1.0, 0.0, 0.0, 0.0)
n, period = len(cache.cycle_q), cache.cycle_period
out = []
for i in range(35):
    t = i / 35
    stab.on_imu(t, level)
    d = stab.on_joints(t + 0.001, cache.cycle_q[int(t / period * n) % n])
q = cache.cycle_q[0].copy()
tips = cache.model.tips_in_body(q)
tips[0] += (0.045, 0.045, 0.0)
stab.on_imu(1.0, level)
d = stab.on_joints(1.001, cache.model.solve_ik(tips, q))
t = 1.001
while d.kind.value != "recover" and t < 1.5:
    t += 0.01
    d = stab.on_imu(t, level)
out.append([d.kind.value, d.reason, d.path.tobytes().hex(), d.times.tobytes().hex()])
skip = {"plan_time_s", "call_time_s"}
out.append([{k: v for k, v in e.items() if k not in skip} for e in stab.log.of("attempt")])
stab.close()
print(json.dumps(out))
"""

# A short closed-loop plate episode (lf, condition both) at compute_scale 50, where the
# board's planning cap fires: its events and metrics as JSON.
EPISODE = """
import json, sys
from dataclasses import replace
from hexrun import load
from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.experiment import Trial, run_episode, setup_for
from hexsim.experiment.settings import world_from_config
config = load_config(sys.argv[1])
timing = world_from_config(config).timing
timing = replace(timing, compute=replace(timing.compute, scale=50.0))
setup = setup_for(config, build_robot(config), load(sys.argv[2]), timing=timing)
ep = run_episode(setup.with_footholds(), Trial("lf", "both", seed=1000))
rec = [list(r) for r in ep.recoveries]
print(json.dumps({"events": ep.events, "recoveries": rec}, default=str))
"""


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def _run(script: str, *args: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run([sys.executable, "-c", script, *args], capture_output=True,
                          text=True, env=env, cwd=REPO, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_the_configs_costs_are_the_committed_measurement(default_config: HexstabConfig
                                                         ) -> None:
    """The config states the model's every key; its costs and spreads are those of the
    committed bench/compute_cost.py run on the path it names, and so are the defaults."""
    committed = json.loads((REPO / "bench" / "results" / "compute_cost.json").read_text())
    assert tuple(committed["levels"]) == SPREAD_LEVELS
    config = world_from_config(default_config).timing.compute
    assert config.kind == "work"
    measured = committed["paths"][config.path]
    for model in (config, ComputeModel()):
        for name, key in US_KEYS.items():
            assert getattr(model, name) * 1e6 == pytest.approx(measured[key], rel=0.01), key
        for key in SPREADS:
            assert getattr(model, key) == pytest.approx(measured[key], rel=0.01), key
    assert {f.name for f in fields(ComputeModel)} - {"kind", "scale"} <= {
        f.name for f in fields(config)}
    assert set(committed["paths"]) == {"compiled", "numpy"}


def test_a_spread_must_rise(default_config: HexstabConfig) -> None:
    with pytest.raises(ConfigError, match="imu_spread"):
        ComputeModel(imu_spread=(1.0, 0.5, *(1.0,) * (len(SPREAD_LEVELS) - 2)))
    with pytest.raises(ConfigError, match="attempt_spread"):
        ComputeModel(attempt_spread=(1.0, 2.0))


def test_the_draws_are_seeded_and_follow_the_measured_spread() -> None:
    model = ComputeModel()
    costs = {}
    for seed in (1, 1, 2):
        board = BoardTime(model, seed)
        drawn = []
        for _ in range(4000):
            board.begin()
            drawn.append(board.cost("joint", None))
        costs.setdefault(seed, []).append(np.array(drawn))
    assert np.array_equal(costs[1][0], costs[1][1])
    assert not np.array_equal(costs[1][0], costs[2][0])
    factors = costs[1][0] / model.joint_call
    # the inner quantiles of the draws are the measured ones; the tails are reached
    spread = dict(zip(SPREAD_LEVELS, model.joint_spread, strict=True))
    for level in (0.1, 0.25, 0.5, 0.75, 0.9, 0.95):
        assert np.quantile(factors, level) == pytest.approx(spread[level], rel=0.1, abs=0.02)
    assert spread[0.99] < factors.max() <= spread[1.0]
    assert factors.min() >= spread[0.0]


def _walk(stab: Stabiliser, cache: StableCache, board: BoardTime | None) -> None:
    n, period = len(cache.cycle_q), cache.cycle_period
    for i in range(35):
        t = i / 35
        if board is not None:
            board.begin()
        stab.on_imu(t, LEVEL)
        if board is not None:
            board.begin()
        stab.on_joints(t + 0.001, cache.cycle_q[int(t / period * n) % n])


def _slip(cache: StableCache) -> np.ndarray:
    q = cache.cycle_q[0].copy()
    tips = cache.model.tips_in_body(q)
    tips[0] += (0.045, 0.045, 0.0)
    return cache.model.solve_ik(tips, q)


def test_a_fast_modelled_clock_fires_the_cap_at_the_modelled_time(cache: StableCache) -> None:
    """A board whose every state costs 200 us (the budget, 50 ms, is 250 states): the
    tutorial's slip needs more, so every attempt is cut at the modelled 50 ms and is a hold
    ("timeout", capped), and the recovery goes on trying the next candidates."""
    config = load_runtime_config(REPO / "configs" / "phantomx_tripod.toml")
    model = ComputeModel()
    rate = 200e-6  # [s] per state on the modelled board
    board = BoardTime(ComputeModel(scale=rate / model.per_state,
                                   attempt_spread=(1.0,) * len(SPREAD_LEVELS)), 7)
    stab = Stabiliser(cache, config, clock=board)
    assert stab.clock is board
    _walk(stab, cache, board)
    board.begin()
    stab.on_imu(1.0, LEVEL)
    t, decisions = 1.001, []
    board.begin()
    decisions.append(stab.on_joints(t, _slip(cache)))
    for _ in range(5):
        t += 0.01
        board.begin()
        decisions.append(stab.on_imu(t, LEVEL))
    attempts = stab.log.of("attempt")
    assert len(attempts) == 6
    for d, e in zip(decisions, attempts, strict=True):
        assert d.kind is Kind.HOLD and d.reason.endswith(": timeout"), d.reason
        assert e["status"] == "timeout" and e["capped"] and d.attempt.capped
        assert e["plan_time_s"] == pytest.approx(e["states_checked"] * rate, rel=1e-9)
        # a check is refused when it would end after the cap: the cost of a check is
        # learnt as it goes, so the cap may be passed, or fall short, by about one edge
        assert config.plan_budget - 40 * rate < e["plan_time_s"] \
            <= config.plan_budget + 33 * rate
    assert board() == pytest.approx(sum(e["states_checked"] for e in attempts) * rate,
                                    rel=1e-9)
    stab.close()


def test_the_default_clock_leaves_the_tutorial_slip_as_it_was(runtime_artefact: Path) -> None:
    """The tutorial's slip in a fresh process: the wall clock (the default) and a modelled
    clock that never reaches the cap make the same decisions, bit for bit, and the same
    attempts (their times aside); the slip is recovered as docs/tutorial.md shows."""
    toml = str(REPO / "configs" / "phantomx_tripod.toml")
    wall = json.loads(_run(TUTORIAL, str(runtime_artefact), toml, "wall"))
    board = json.loads(_run(TUTORIAL, str(runtime_artefact), toml, "board"))
    assert wall[0][0] == "recover"
    assert not any(e["capped"] for e in wall[1])
    assert wall == board


def test_a_closed_loop_episode_under_the_work_model_ignores_the_load(
        runtime_artefact: Path) -> None:
    """At compute_scale 50 the board's cap fires during the recovery; the same episode run
    alone and beside a process that keeps every core busy gives the same events (the
    planning times included: they are the board's) and recoveries."""
    args = (str(REPO / "configs" / "phantomx_tripod.toml"), str(runtime_artefact))
    quiet = json.loads(_run(EPISODE, *args))
    burn = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(os.cpu_count() or 1)]
    try:
        loaded = json.loads(_run(EPISODE, *args))
    finally:
        for p in burn:
            p.kill()
            p.wait()
    attempts = [e for e in quiet["events"] if e["event"] == "attempt"]
    assert attempts and any(e.get("capped") for e in attempts), "the cap never fired"
    assert quiet == loaded
