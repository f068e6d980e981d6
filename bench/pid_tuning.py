"""Tune the PID baseline's P, I and D gains: a step response on plain floor, then slips of the
tuning stream.

The baseline (``hexsim.control.pid``) is tuned as its user would tune it, on the world it runs
in, but never on a reported slip:

1. **Step response, plain floor.** The robot walks with a constant 3 deg roll and 3 deg pitch
   posing offset switched on at the start (``PidConfig.bias``); the PID has to level it. For
   every (kp, ki, kd) of the grid: IAE, the integral of |roll| + |pitch| of the true body
   over the first 4 s [deg s], and whether the doubled gains still walk without oscillating
   (sigma over the last 4 s below 2x the open-loop walk's + 0.05 deg: a gain margin of 2).
2. **Slips of the tuning stream.** The margin-safe grid points with the lowest IAE
   (``--finalists``) each run the plate scenario's tuning-stream slips (every leg, trials
   0-1; ``hexsim.experiment.scenario.draws``) under condition ``pid``. The chosen gains have
   the lowest mean sigma (roll and pitch averaged over the slips every finalist met: a run
   whose foot missed the plate has no window), the experiment's headline figure.

Run: ``python bench/pid_tuning.py [CONFIG] [--jobs 2] [--out FOLDER]`` (a few minutes on 2
cores); writes ``pid_tuning.json`` into ``--out`` (``artifacts/bench/`` by default for the
default config; with your own config ``--out`` is needed: the results are your robot's). Put
the chosen gains into the config's ``[baseline]`` (docs/experiments.md, "Tuning the PID on
your robot").
"""

from __future__ import annotations

import math
import multiprocessing as mp
from dataclasses import replace
from typing import Annotated, Any

import numpy as np
import typer
from _common import CONFIG, OUT, ConfigArg, OutOption, bench_app, machine, write_json

from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.control import PidConfig
from hexsim.experiment import Setup, Trial, run_episode, setup_for
from hexsim.experiment.run.rows import slip_row
from hexsim.experiment.scenario.draws import draw_trial, plain_seed

BIAS = (math.radians(3.0), math.radians(3.0))
WALK_S = 8.0
GRID = {"kp": (0.0, 0.25, 0.5, 1.0), "ki": (0.0, 2.0, 4.0, 8.0, 16.0),
        "kd": (0.0, 0.02, 0.05, 0.1)}
TRIALS = (0, 1)  # of the tuning stream

_SETUP: Setup | None = None  # set before forking


def measure(setup: Setup, pid: PidConfig, condition: str = "pid") -> tuple[float, np.ndarray]:
    """IAE of the first 4 s [deg s] and sigma (roll, pitch) of the last 4 s [deg] of a plain
    walk of the tuning stream under ``pid``."""
    ep = run_episode(replace(setup, pid=pid), Trial(None, condition, seed=plain_seed("tuning", 1)),
                     duration_s=WALK_S)
    t, rp = ep.truth[:, 0] - ep.t_walk, np.degrees(np.abs(ep.truth[:, 1:]))
    first = (t >= 0) & (t < 4.0)
    last = t >= WALK_S - 4.0
    iae = float(np.sum(rp[first].sum(axis=1)) * 0.01)
    return iae, np.degrees(ep.truth[last, 1:]).std(axis=0)


def _step(gains: tuple[float, float, float]) -> dict[str, Any]:
    kp, ki, kd = gains
    assert _SETUP is not None
    iae, _ = measure(_SETUP, PidConfig(kp=kp, ki=ki, kd=kd, bias=BIAS))
    _, sigma2 = measure(_SETUP, PidConfig(kp=min(2 * kp, 10), ki=2 * ki, kd=min(2 * kd, 1)))
    return {"kp": kp, "ki": ki, "kd": kd, "iae_deg_s": iae, "sigma_2x_deg": sigma2.tolist()}


def _slip(args: tuple[tuple[float, float, float], int, int]) -> dict[str, Any]:
    (kp, ki, kd), leg_index, k = args
    setup = _SETUP
    assert setup is not None and setup.scale is not None
    legs = setup.robot.model.leg_names
    trial = draw_trial("tuning", 1, leg_index, k, legs[leg_index], "pid", setup.scale.stride,
                       setup.scenario)
    s = replace(setup, pid=PidConfig(kp=kp, ki=ki, kd=kd))
    row = slip_row(s, run_episode(s, trial))
    return {"gains": [kp, ki, kd], "leg": legs[leg_index], "trial": k,
            **{key: row[key] for key in ("sigma_roll_deg", "sigma_pitch_deg", "rms_tilt_deg",
                                         "peak_roll_deg", "peak_pitch_deg")}}


def score(chosen: list[tuple[float, float, float]],
          slips: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each finalist's mean sigma and rms tilt over the slips every finalist met (a run whose
    foot missed the plate has no window: comparing on the slips all met keeps the pairing)."""
    def key(s: dict[str, Any]) -> tuple[str, int]:
        return s["leg"], s["trial"]

    met = {key(s) for s in slips if math.isfinite(s["sigma_roll_deg"])}
    for s in slips:
        if not math.isfinite(s["sigma_roll_deg"]):
            met.discard(key(s))
    out = []
    for g in chosen:
        mine = [s for s in slips if tuple(s["gains"]) == g and key(s) in met]
        out.append({"kp": g[0], "ki": g[1], "kd": g[2], "slips": len(mine),
                    "sigma_mean_deg": float(np.mean([(s["sigma_roll_deg"] + s["sigma_pitch_deg"])
                                                     / 2 for s in mine])),
                    "rms_tilt_mean_deg": float(np.mean([s["rms_tilt_deg"] for s in mine]))})
    return out


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, out_folder: OutOption = OUT,
         jobs: Annotated[int, typer.Option(help="Worker processes.", min=1)] = 2,
         finalists: Annotated[int, typer.Option(help="Grid points tried on slips.",
                                                min=1)] = 6) -> None:
    global _SETUP
    config = load_config(config_path)
    _SETUP = setup_for(config, build_robot(config), None).with_footholds()  # the config's world
    _, sigma_open = measure(_SETUP, PidConfig(kp=0.0, ki=0.0), "none")
    iae_open, _ = measure(_SETUP, PidConfig(kp=0.0, ki=0.0, bias=BIAS))
    grid = [(kp, ki, kd) for kp in GRID["kp"] for ki in GRID["ki"] for kd in GRID["kd"]
            if kp or ki]
    with mp.get_context("fork").Pool(jobs) as pool:
        rows = pool.map(_step, grid)
        for r in rows:
            r["margin_ok"] = bool(np.all(np.array(r["sigma_2x_deg"]) < 2 * sigma_open + 0.05))
        safe = sorted((r for r in rows if r["margin_ok"]), key=lambda r: r["iae_deg_s"])
        chosen = [(r["kp"], r["ki"], r["kd"]) for r in safe[:finalists]]
        legs = range(len(_SETUP.robot.model.leg_names))
        slips = pool.map(_slip, [(g, i, k) for g in chosen for i in legs for k in TRIALS])
    finals = score(chosen, slips)
    for f in finals:
        print(f"kp {f['kp']:4.2f} ki {f['ki']:5.1f} kd {f['kd']:4.2f}: mean sigma "
              f"{f['sigma_mean_deg']:.3f} deg, rms tilt {f['rms_tilt_mean_deg']:.3f} deg on "
              f"{f['slips']} slips", flush=True)
    best = min(finals, key=lambda f: f["sigma_mean_deg"])
    out = {"machine": machine(), "stream": "tuning", "bias_deg": [3.0, 3.0], "walk_s": WALK_S,
           "open_loop_iae_deg_s": iae_open, "open_loop_sigma_deg": sigma_open.tolist(),
           "grid": rows, "finalists": finals, "slips": slips, "chosen": best}
    path = write_json(out_folder, "pid_tuning.json", out)
    print(f"open loop IAE {iae_open:.2f} deg s; chosen kp {best['kp']}, ki {best['ki']}, "
          f"kd {best['kd']} (mean sigma {best['sigma_mean_deg']:.3f} deg) -> {path}")


if __name__ == "__main__":
    app()
