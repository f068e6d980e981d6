"""What a stabiliser call costs on this machine: the constants of the work-based compute model.

The experiment's compute-time model (``hexsim.control.controller.ComputeModel``, kind
``work``) charges each call a fixed cost by kind (a joint sample, an IMU sample) and a
planning attempt a fixed cost plus a cost per state the validity rule checked. This script
measures them: it runs slip episodes of condition ``both`` (plate scenario, every leg, the
tuning stream's first trial) with the stabiliser's calls timed, then takes the median of the calls
without planning per kind, and fits the attempts' time (median of time minus a per-state
slope, the slope by least absolute deviations over a grid). Run it on a quiet machine::

    python bench/compute_cost.py [CONFIG ARTEFACT] [--out FOLDER]

It writes ``compute_cost.json`` (into ``artifacts/bench/`` by default); the defaults of
``ComputeModel`` are its figures, rounded.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np
from _common import (
    ARTEFACT,
    CONFIG,
    OUT,
    ArtefactArg,
    ConfigArg,
    OutOption,
    bench_app,
    machine,
    write_json,
)

import hexrun.stabiliser as stabiliser
from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.experiment import run_episode, setup_for
from hexsim.experiment.scenario.draws import draw_trial

CALLS: dict[str, list[tuple[float, int, int]]] = {"on_joints": [], "on_imu": []}


def _timed(name: str) -> Any:
    real = getattr(stabiliser.Stabiliser, name)

    def call(self: stabiliser.Stabiliser, *args: Any) -> Any:
        before = self.log.counts["attempt"]
        t0 = time.perf_counter()
        d = real(self, *args)
        dt = time.perf_counter() - t0
        attempted = self.log.counts["attempt"] > before
        states = int(self.log.last["attempt"].get("states_checked", 0)) if attempted else -1
        CALLS[name].append((dt, int(attempted), states))
        return d
    return call


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         out_folder: OutOption = OUT) -> None:
    config = load_config(config_path)
    setup = setup_for(config, build_robot(config), load(artefact)).with_footholds()
    for name in CALLS:
        setattr(stabiliser.Stabiliser, name, _timed(name))
    legs = setup.robot.model.leg_names
    for i, leg in enumerate(legs):
        run_episode(setup, draw_trial("tuning", 1, i, 0, leg, "both", setup.scale.stride,
                                      setup.scenario))
    plain = {name: statistics.median(dt for dt, a, _ in v if not a) for name, v in CALLS.items()}
    att = np.array([(dt, s) for v in CALLS.values() for dt, a, s in v if a], dtype=float)
    best = (np.inf, 0.0, 0.0)
    for slope in np.linspace(0.0, 20e-6, 201):  # least absolute deviations, by grid
        rest = att[:, 0] - slope * att[:, 1]
        base = float(np.median(rest))
        err = float(np.sum(np.abs(rest - base)))
        if err < best[0]:
            best = (err, base, float(slope))
    _, fixed, per_state = best
    fixed -= plain["on_joints"]  # the attempt's own cost, beyond the call it is part of
    out = {"what": __doc__.split("\n\n")[1].replace("\n", " "), "machine": machine(),
           "joint_call_us": plain["on_joints"] * 1e6, "imu_call_us": plain["on_imu"] * 1e6,
           "attempt_us": fixed * 1e6, "state_us": per_state * 1e6, "attempts": len(att),
           "states_checked_median": float(np.median(att[:, 1])) if len(att) else 0.0,
           "calls": {k: len(v) for k, v in CALLS.items()}}
    print(f"joint call {out['joint_call_us']:.0f} us, IMU call {out['imu_call_us']:.0f} us, "
          f"attempt {out['attempt_us']:.0f} us + {out['state_us']:.2f} us/state "
          f"({len(att)} attempts)")
    print(f"-> {write_json(out_folder, 'compute_cost.json', out)}")


if __name__ == "__main__":
    app()
