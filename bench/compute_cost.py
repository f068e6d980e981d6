"""What a stabiliser call costs on this machine, on each kernel path: the work compute model's.

The experiment's compute-time model (``hexsim.control.compute.ComputeModel``, kind ``work``)
charges each call a fixed cost by kind (a joint sample, an IMU sample) and a call that plans
a planning attempt's fixed cost plus a planning cost per state the validity rule checked,
each call's cost times a factor drawn from the measured spread. This script measures them on
both kernel paths (the runtime key ``kernels``: compiled, numpy) side by side in one run
(each episode on one path, then on the other, so a change of load falls on both): it runs
slip episodes of condition ``both`` (plate scenario, every leg, the tuning stream's first
``--trials`` trials) with the stabiliser's calls timed by wall clock and its planning cap
lifted; the medians of the calls without planning per kind; per attempt the planning time
(the attempt event's ``plan_time_s``) over the states checked (median: the per-state cost)
and the rest of the call beyond the kind's median and the states' cost (median: the fixed
cost), every attempt kept in the output; and each call's time over the model's, by kind
(joint, IMU, a call that plans), at the quantiles of ``SPREAD_LEVELS`` (the spreads, tails
included). Run it on a quiet machine::

    python bench/compute_cost.py [CONFIG ARTEFACT] [--trials N] [--out FOLDER]

It writes ``compute_cost.json`` (into ``artifacts/bench/`` by default); the ``[experiment]``
costs of the config, and the defaults of ``ComputeModel``, are its ``compute_path``'s figures
(``tests/test_compute_model.py`` checks they agree).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace
from functools import partial
from typing import Annotated, Any

import numpy as np
import typer
from _common import (
    ARTEFACT,
    CONFIG,
    NO_WALL_CAP_S,
    OUT,
    ArtefactArg,
    ConfigArg,
    OutOption,
    bench_app,
    machine,
    write_json,
)

from hexrun.artefact.reader import load
from hexrun.config import RuntimeConfig, load_config
from hexrun.model.robot import build_robot
from hexrun.stabiliser import Decision, Stabiliser
from hexsim.control.compute import COMPUTE_PATHS, SPREAD_LEVELS
from hexsim.experiment import run_episode, setup_for
from hexsim.experiment.scenario.draws import draw_trial

Call = tuple[str, float, int, float]  # kind, wall time [s], states checked (-1: no plan), plan [s]


class _Timed(Stabiliser):
    """hexrun's stabiliser with its sensor calls timed (wall clock) into ``calls``."""

    calls: list[Call]

    def _timed(self, kind: str, call: Any, *args: Any) -> Decision:
        before = self.log.counts["attempt"]
        t0 = time.perf_counter()
        d = call(*args)
        dt = time.perf_counter() - t0
        if self.log.counts["attempt"] > before:
            last = self.log.last["attempt"]
            self.calls.append((kind, dt, int(last.get("states_checked", 0)),
                               float(last.get("plan_time_s", 0.0))))
        else:
            self.calls.append((kind, dt, -1, 0.0))
        return d

    def on_joints(self, t: float, q: Any) -> Decision:
        return self._timed("joint", super().on_joints, t, q)

    def on_imu(self, t: float, quat: Any) -> Decision:
        return self._timed("imu", super().on_imu, t, quat)


def _quantiles(x: np.ndarray) -> list[float]:
    return [float(v) for v in np.quantile(x, SPREAD_LEVELS)] if len(x) else []


def costs(calls: list[Call]) -> dict[str, Any]:
    """The model's constants and spreads from the timed calls."""
    base = {k: statistics.median(dt for kind, dt, s, _ in calls if kind == k and s < 0)
            for k in ("joint", "imu")}
    plain = {k: np.array([dt / base[kind] for kind, dt, s, _ in calls if s < 0 and kind == k])
             for k in base}
    att = [(base[kind], dt, s, plan) for kind, dt, s, plan in calls if s >= 0]
    per_state = statistics.median(plan / s for _, _, s, plan in att if s > 0)
    fixed = statistics.median(dt - b - per_state * s for b, dt, s, _ in att)
    ratio = np.array([dt / (b + fixed + per_state * s) for b, dt, s, _ in att])
    times = np.array([dt for _, dt, _, _ in att])
    return {"joint_call_us": base["joint"] * 1e6, "imu_call_us": base["imu"] * 1e6,
            "attempt_us": fixed * 1e6, "state_us": per_state * 1e6,
            "joint_spread": _quantiles(plain["joint"]), "imu_spread": _quantiles(plain["imu"]),
            "attempt_spread": _quantiles(ratio),
            "attempts": len(att), "states_checked_median": float(np.median([a[2] for a in att])),
            "attempt_call_ms": {"median": float(np.median(times)) * 1e3,
                                "p99": float(np.quantile(times, 0.99)) * 1e3,
                                "max": float(times.max()) * 1e3},
            "calls": {k: sum(1 for c in calls if c[0] == k) for k in ("joint", "imu")},
            "attempt_calls": [{"kind": kind, "call_us": dt * 1e6, "states": s,
                               "plan_us": plan * 1e6} for kind, dt, s, plan in calls if s >= 0]}


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         out_folder: OutOption = OUT,
         trials: Annotated[int, typer.Option(min=1, help="Trials per leg and path.")] = 8
         ) -> None:
    config = load_config(config_path)
    setup = setup_for(config, build_robot(config), load(artefact)).with_footholds()
    legs = setup.robot.model.leg_names
    calls: dict[str, list[Call]] = {path: [] for path in COMPUTE_PATHS}

    def timed(cache: Any, runtime: RuntimeConfig, *, clock: Any = None,
              path: str = "") -> Stabiliser:
        stab = _Timed(cache, replace(runtime, kernels=path, plan_budget=NO_WALL_CAP_S))
        stab.calls = calls[path]  # wall time: the modelled clock is what is being measured
        return stab

    for path in COMPUTE_PATHS:  # compile (or load) the kernels first
        timed(setup.cache, config.runtime, path=path).close()
        calls[path].clear()
    for trial in range(trials):  # the paths side by side: the same load on both
        for i, leg in enumerate(legs):
            for path in COMPUTE_PATHS:
                run_episode(setup, draw_trial("tuning", 1, i, trial, leg, "both",
                                              setup.scale.stride, setup.scenario),
                            make_stabiliser=partial(timed, path=path))
    paths = {path: costs(calls[path]) for path in COMPUTE_PATHS}
    for path, r in paths.items():
        print(f"{path}: joint call {r['joint_call_us']:.0f} us, IMU call "
              f"{r['imu_call_us']:.0f} us, attempt {r['attempt_us']:.0f} us + "
              f"{r['state_us']:.2f} us/state ({r['attempts']} attempts; spread "
              f"{r['attempt_spread'][0]:.2f}-{r['attempt_spread'][-1]:.2f})")
    out = {"what": __doc__.split("\n\n")[1].replace("\n", " "), "machine": machine(),
           "levels": list(SPREAD_LEVELS), "trials": trials, "paths": paths}
    print(f"-> {write_json(out_folder, 'compute_cost.json', out)}")


if __name__ == "__main__":
    app()
