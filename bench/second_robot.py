"""Do hexrun's default runtime lengths suit a smaller hexapod? The plate slip on generated robots.

Issue 10, section 4: the second-robot test (tests/test_second_robot.py) runs a generated
hexapod (hexsim.synthetic.robots) whose TOML leaves the tracking detector's tip limits and the
recovery path's tip step to hexrun, which derives them from the foot reach. This script
measures why: for two generated robots, the test's (links 40 / 70 / 250 mm, stance 200 mm
high) and a compact one (tibia 150 mm, stance 110 mm), each with the default config's
``[runtime]`` lengths copied (the default PhantomX's: ``track_travel_mm`` 20,
``track_speed_mm_s`` 250, ``path_tip_step_mm`` 3, ``joint_speed_rad_s`` 2; "hexrun
defaults" in the JSON, the defaults before they were derived) and with them derived from its
own reach and URDF, it runs the plate scenario on every leg (3 trials, conditions none and
both) and a plain-floor walk, and reports per variant: sigma and peak tilt (means over
legs), runs with a detection, recoveries, topples, false detections.

Run::

    python bench/second_robot.py [--out FOLDER]   # about 4 min on 2 cores

It writes ``second_robot.json`` (into ``artifacts/bench/`` by default).
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from _common import CONFIG, OUT, OutOption, bench_app, machine, write_json

from hexcache.build import build_cache
from hexgait import TripodGait
from hexrun.artefact.compat import runtime_scaled
from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.experiment import Protocol
from hexsim.experiment.run.protocol import make_setup, run_protocol
from hexsim.experiment.settings import world_from_config
from hexsim.synthetic.robots import HexapodSpec

ROBOTS = {"test (tibia 250 mm)": HexapodSpec(),
          "compact (tibia 150 mm)": HexapodSpec(name="hexa60_compact", tibia=0.15,
                                                body_height=0.11, foot_reach=0.15)}


def _mean(values: list[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def measure(spec: HexapodSpec, folder: Path) -> dict[str, Any]:
    """The plate protocol on ``spec`` (every leg, 3 trials, none and both, plain walk)."""
    toml = spec.write(folder)
    config = load_config(toml)
    artefact = folder / "cache.h5"
    build_cache(config, artefact, seeds=8, nodes_per_tree=150, jobs=2)
    world = world_from_config(config)
    timing = replace(world.timing, plain_walk_s=30.0)
    protocol = Protocol(legs=config.robot.legs, trials=3, conditions=("none", "both"),
                        jobs=2, scenario=world.scenario("plate"), timing=timing)
    gait = TripodGait(build_robot(config), config.gait)
    t0 = time.perf_counter()
    result = run_protocol(make_setup(toml, artefact, protocol.scenario, timing), protocol)
    used = runtime_scaled(load(artefact), config.runtime)  # what the stabiliser runs with
    out: dict[str, Any] = {"runtime": {k: getattr(used, k) for k in (
                               "track_travel", "track_speed", "path_tip_step", "joint_speed")},
                           "wall_s": time.perf_counter() - t0, "conditions": {}}
    for cond in protocol.conditions:
        rows = [r for r in result.slip_rows if r["condition"] == cond]
        out["conditions"][cond] = {
            "runs": len(rows),
            "sigma_roll_deg": _mean([r["sigma_roll_deg"] for r in rows]),
            "sigma_pitch_deg": _mean([r["sigma_pitch_deg"] for r in rows]),
            "peak_tilt_deg": _mean([max(r["peak_roll_deg"], r["peak_pitch_deg"]) for r in rows]),
            "slip_mm": _mean([1000 * r["slip_m"] for r in rows]),
            "runs_with_detection": sum(r["detections"] > 0 for r in rows),
            "t_detect_s": _mean([r["t_detect_s"] for r in rows]),
            "recoveries": sum(r["recoveries"] for r in rows),
            "unrecovered": sum(r["unrecovered"] for r in rows),
            "topples": sum(r["toppled"] for r in rows),
            "onset_minus_landing_s": _mean([r["t_onset_s"] - gait.landing_time(
                r["leg"], int(r["touchdown"])) for r in rows]),
        }
    out["plain"] = [{k: r[k] for k in ("condition", "walk_s", "false_detections", "toppled")}
                    for r in result.plain_rows]
    return out


app = bench_app(__doc__)


@app.command()
def main(out: OutOption = OUT) -> None:
    results: dict[str, Any] = {}
    default = load_config(CONFIG).runtime  # the lengths of a config copied from the default
    copied = {"track_travel_mm": default.track_travel * 1e3,
              "track_speed_mm_s": default.track_speed * 1e3,
              "path_tip_step_mm": default.path_tip_step * 1e3,
              "joint_speed_rad_s": default.joint_speed}
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec in ROBOTS.items():
            for runtime, scaled in (("hexrun defaults", False), ("scaled", True)):
                label = f"{name}, runtime {runtime}"
                folder = Path(tmp) / f"{spec.name}_{int(scaled)}"
                extra = {} if scaled else {"runtime": copied}  # else derived from its reach
                results[label] = measure(replace(spec, extra_toml=extra), folder)
                c = results[label]["conditions"]
                print(f"{label}: none sigma {c['none']['sigma_pitch_deg']:.2f}, both sigma "
                      f"{c['both']['sigma_pitch_deg']:.2f} deg pitch; detected "
                      f"{c['both']['runs_with_detection']}/{c['both']['runs']}, false "
                      f"{[p['false_detections'] for p in results[label]['plain']]}", flush=True)
    payload = {"machine": machine(), "robots": {k: {"tibia_m": s.tibia, "body_height_m":
                                                    s.body_height, "foot_reach_m": s.foot_reach,
                                                    "mass_kg": s.total_mass}
                                                for k, s in ROBOTS.items()},
               "results": results}
    print(write_json(out, "second_robot.json", payload))


if __name__ == "__main__":
    app()
