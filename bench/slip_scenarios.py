"""How harsh is the simulated slip? The unstabilised robot under scenario variants, and one
executor ablation.

Part 1 runs condition ``none`` (no controller at all) for every leg, trial 0, under each
scenario variant below and reports the mean over legs of sigma roll/pitch in the metrics
window (the same metric as the experiment) and of the peak |pitch|. This is how the
experiment's scenario (``hexsim.scenario.Scenario`` defaults) was chosen: by the
unstabilised slip only, never by how the stabiliser fares.

Part 2 runs condition ``both`` on the chosen scenario with the executor's ``bumpless``
option on and off (docs/experiments.md, "Executing a recovery path").

Run: ``python bench/slip_scenarios.py`` (about 2 minutes on 2 cores); writes
bench/results/slip_scenarios.json. Needs artifacts/phantomx_tripod.h5 for part 2.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.robot import build_robot
from hexsim.executor import ExecutorConfig
from hexsim.experiment import Protocol, run_protocol
from hexsim.runner import Setup, measure_footholds
from hexsim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
LEGS = ("lf", "rf", "lm", "rm", "lr", "rr")
CHOSEN = Scenario()
VARIANTS = [  # (name, scenario changes, gait changes, stance changes)
    ("servos kp 11 (AX slope 32), plate mu 0.1", {"servo_kp": 11.0, "plate_friction": 0.1},
     {}, {}),
    ("servos kp 11, plate mu 0.05", {"servo_kp": 11.0}, {}, {}),
    ("servos kp 5.56 (slope 64), plate mu 0.05 [chosen]", {}, {}, {}),
    ("servos kp 5.56, plate mu 0.2", {"plate_friction": 0.2}, {}, {}),
    ("servos kp 2.78 (slope 128), plate mu 0.05", {"servo_kp": 2.78}, {}, {}),
    ("floor mu 0.6", {"floor_friction": 0.6}, {}, {}),
    ("plate 25 x 25 cm", {"plate_size": (0.25, 0.25)}, {}, {}),
    ("step 90 mm (0.16 m/s)", {}, {"step_length": 0.09}, {}),
    ("wider stance: reach 310 mm, height 330 mm", {}, {}, {"foot_reach": 0.31,
                                                         "body_height": 0.33}),
]


def unstabilised(name: str, scenario: dict, gait: dict, stance: dict) -> dict:
    base = load_config(ROOT / "configs" / "phantomx_tripod.toml")
    config = replace(base, gait=replace(base.gait, **gait), stance=replace(base.stance, **stance))
    sc = replace(CHOSEN, **scenario)
    setup = Setup(config, build_robot(config), None, scenario=sc)
    setup = replace(setup, footholds=measure_footholds(setup))
    result = run_protocol(setup, Protocol(legs=LEGS, trials=1, conditions=("none",),
                                          plain_walk=False, scenario=sc))
    rows = result.slip_rows
    out = {k: float(np.mean([r[k] for r in rows]))
           for k in ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg", "peak_pitch_deg")}
    print(f"{name:52s} sigma r/p {out['sigma_roll_deg']:.2f}/{out['sigma_pitch_deg']:.2f} deg, "
          f"peak r/p {out['peak_roll_deg']:.1f}/{out['peak_pitch_deg']:.1f} deg", flush=True)
    return {"variant": name, "scenario": scenario, "gait": gait, "stance": stance, **out}


def ablation(bumpless: bool) -> dict:
    config = load_config(ROOT / "configs" / "phantomx_tripod.toml")
    setup = Setup(config, build_robot(config), load(ROOT / "artifacts" / "phantomx_tripod.h5"),
                  executor=ExecutorConfig(bumpless=bumpless))
    setup = replace(setup, footholds=measure_footholds(setup))
    result = run_protocol(setup, Protocol(legs=LEGS, trials=1, conditions=("both",),
                                          plain_walk=False))
    rows = result.slip_rows
    out = {"bumpless": bumpless,
           "sigma_roll_deg": float(np.mean([r["sigma_roll_deg"] for r in rows])),
           "sigma_pitch_deg": float(np.mean([r["sigma_pitch_deg"] for r in rows])),
           "attempts": float(np.mean([r["attempts"] for r in rows])),
           "topples": int(sum(r["toppled"] for r in rows))}
    print(f"both, bumpless {bumpless!s:5s}: sigma r/p {out['sigma_roll_deg']:.2f}/"
          f"{out['sigma_pitch_deg']:.2f} deg, attempts {out['attempts']:.1f}, topples "
          f"{out['topples']}/{len(rows)}", flush=True)
    return out


def main() -> int:
    variants = [unstabilised(*v) for v in VARIANTS]
    ablations = [ablation(False), ablation(True)]
    path = ROOT / "bench" / "results" / "slip_scenarios.json"
    path.write_text(json.dumps({"unstabilised": variants, "executor_ablation": ablations},
                               indent=2) + "\n", encoding="utf-8")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
