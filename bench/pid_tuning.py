"""Tune the PID baseline's gains on plain floor (no plate): step response to a tilt disturbance.

The baseline (``hexsim.control.pid``) must be tuned without looking at the slip test. Here
the robot walks on plain floor with a constant 3 deg roll and 3 deg pitch posing offset
switched on at the start of the walk (``PidConfig.bias``): the body tilts by about that much
and the PID has to level it. For every (kp, ki) on a grid we measure

- IAE: the integral of |roll| + |pitch| of the true body over the first 4 s of walking [deg s];
- sigma: the standard deviation of roll and pitch over the last 4 s (oscillation) [deg].

The chosen gains minimise IAE among the grid points whose doubled gains still walk without
oscillating (sigma at 2x gains below 2x the open-loop walk's): a gain margin of 2.

Run: ``python bench/pid_tuning.py [CONFIG] [--out FOLDER]`` (about a minute); writes
``pid_tuning.json`` (into ``artifacts/bench/`` by default).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from _common import CONFIG, OUT, ConfigArg, OutOption, bench_app, write_json

from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.control import PidConfig
from hexsim.experiment import Setup, Trial, run_episode, setup_for
from hexsim.experiment.scenario.draws import plain_seed

BIAS = (math.radians(3.0), math.radians(3.0))
WALK_S = 8.0


def measure(setup: Setup, pid: PidConfig, condition: str = "pid") -> tuple[float, np.ndarray]:
    ep = run_episode(replace(setup, pid=pid), Trial(None, condition, seed=plain_seed("tuning", 1)),
                     duration_s=WALK_S)
    t, rp = ep.truth[:, 0] - ep.t_walk, np.degrees(np.abs(ep.truth[:, 1:]))
    first = (t >= 0) & (t < 4.0)
    last = t >= WALK_S - 4.0
    iae = float(np.sum(rp[first].sum(axis=1)) * 0.01)
    return iae, np.degrees(ep.truth[last, 1:]).std(axis=0)


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, out_folder: OutOption = OUT) -> None:
    config = load_config(config_path)
    setup = setup_for(config, build_robot(config), None)  # the config's world
    _, sigma_open = measure(setup, PidConfig(kp=0.0, ki=0.0), "none")
    iae_open, _ = measure(setup, PidConfig(kp=0.0, ki=0.0, bias=BIAS))
    rows = []
    for kp in (0.0, 0.25, 0.5, 1.0):
        for ki in (0.0, 1.0, 2.0, 4.0, 8.0, 16.0):
            if kp == 0.0 and ki == 0.0:
                continue
            iae, _ = measure(setup, PidConfig(kp=kp, ki=ki, bias=BIAS))
            _, sigma2 = measure(setup, PidConfig(kp=2 * kp, ki=2 * ki))
            ok = bool(np.all(sigma2 < 2 * sigma_open + 0.05))
            rows.append({"kp": kp, "ki": ki, "iae_deg_s": iae, "sigma_2x_deg": sigma2.tolist(),
                         "margin_ok": ok})
            print(f"kp {kp:4.2f} ki {ki:5.1f}: IAE {iae:6.2f} deg s, sigma at 2x gains "
                  f"{sigma2.round(2)} deg {'ok' if ok else 'OSCILLATES'}", flush=True)
    best = min((r for r in rows if r["margin_ok"]), key=lambda r: r["iae_deg_s"])
    out = {"bias_deg": [3.0, 3.0], "walk_s": WALK_S, "open_loop_iae_deg_s": iae_open,
           "open_loop_sigma_deg": sigma_open.tolist(), "grid": rows, "chosen": best}
    path = write_json(out_folder, "pid_tuning.json", out)
    print(f"open loop IAE {iae_open:.2f} deg s; chosen kp {best['kp']}, ki {best['ki']} "
          f"(IAE {best['iae_deg_s']:.2f}) -> {path}")


if __name__ == "__main__":
    app()
