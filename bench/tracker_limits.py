"""Choose the cycle tracker's limits: its noise floor on plain floor, its reach on slips.

The tracker (``hexrun.detect.tracker``) flags a supporting foot that moves against the other
supporting feet by more than ``track_travel_mm`` or faster than ``track_speed_mm_s``. The
limits must sit above what plain walking gives and below what a slip gives, so they are
chosen here without the stabiliser acting (condition ``none``; the tracker is replayed on
the joint samples the controller received):

- plain floor, the modelled sensors (the tuning stream's plain-walk seeds of protocol seeds
  1-4) and three times their noise (seeds 5-8), 60 s each: the largest and the 99.9th
  percentile of the travel and speed the tracker reports once armed;
- slips: the plate scenario, every leg, trials 0-1 of the tuning stream (drawn like the
  reported protocol's, never one of its slips: hexsim.experiment.scenario.draws): for each
  candidate pair of limits, the foot's true travel in the world (from its
  touchdown on the plate) at the first flagged sample, and the runs never flagged.

Run: ``python bench/tracker_limits.py [CONFIG ARTEFACT] [--jobs 2] [--out FOLDER]`` (about
2 min on 2 cores); writes ``tracker_limits.json`` (into ``artifacts/bench/`` by default).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Annotated

import numpy as np
import typer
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

from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.cycle import cycle_sample_dt
from hexrun.detect.tracker import CycleTracker
from hexrun.model.robot import build_robot
from hexsim.experiment import Setup, Trial, run_episode, setup_for
from hexsim.experiment.scenario.draws import draw_trial, plain_seed
from hexsim.world.sensors import JointSample

PLAIN_S = 60.0
PLAIN_SEEDS = {noise: tuple(plain_seed("tuning", s) for s in seeds)
               for noise, seeds in ((1.0, (1, 2, 3, 4)), (3.0, (5, 6, 7, 8)))}
TUNING_TRIALS = (0, 1)  # of the tuning stream (never a reported slip)
CANDIDATES = ((15.0, 200.0), (20.0, 250.0), (25.0, 300.0), (30.0, 400.0))  # [mm], [mm/s]
_SETUP: Setup | None = None


def _tracker(setup: Setup) -> CycleTracker:
    cache, rc = setup.cache, setup.config.runtime
    assert cache is not None
    return CycleTracker(cache.model, cache.cycle_q, travel_limit=1.0, speed_limit=100.0,
                        rate_samples=rc.track_rate_samples, arm_samples=rc.track_arm_samples,
                        contact_tol=setup.robot.cmap.support.contact_tol,
                        sample_dt=cycle_sample_dt(cache.cycle_time, cache.cycle_period))


def _replay(setup: Setup, streams: list) -> np.ndarray:
    """(n, 3) rows (t [s], max travel [m], max speed [m/s]) of the armed samples."""
    tr = _tracker(setup)
    rows = []
    for s in streams:
        if isinstance(s, JointSample):
            v = tr.update(s.t, s.q)
            if v.armed:
                rows.append((s.t, float(v.travel.max()), float(v.speed.max())))
    return np.array(rows).reshape(-1, 3)


def _plain(args: tuple[float, int]) -> dict:
    noise, seed = args
    setup = _SETUP
    assert setup is not None
    sensors = replace(setup.sensors, joint_noise=setup.sensors.joint_noise * noise,
                      imu_noise=setup.sensors.imu_noise * noise)
    ep = run_episode(replace(setup, sensors=sensors), Trial(None, "none", seed=seed),
                     duration_s=PLAIN_S, record_streams=True)
    a = _replay(setup, ep.streams)
    return {"noise": noise, "seed": seed, "samples": len(a),
            "travel_max_mm": float(a[:, 1].max() * 1e3),
            "travel_p999_mm": float(np.percentile(a[:, 1], 99.9) * 1e3),
            "speed_max_mm_s": float(a[:, 2].max() * 1e3),
            "speed_p999_mm_s": float(np.percentile(a[:, 2], 99.9) * 1e3),
            "t_travel_max_s": float(a[np.argmax(a[:, 1]), 0] - ep.t_walk)}


def _slip(args: tuple[str, int]) -> dict:
    leg, k = args
    setup = _SETUP
    assert setup is not None
    legs = setup.robot.model.leg_names
    trial = draw_trial("tuning", 1, legs.index(leg), k, leg, "none", setup.scale.stride,
                       setup.scenario)
    ep = run_episode(setup, trial, record_streams=True)
    a = _replay(setup, ep.streams)
    i0 = int(np.searchsorted(ep.tick_t, ep.t_onset))
    out = {"leg": leg, "trial": k, "t_onset_s": ep.t_onset}
    for travel, speed in CANDIDATES:
        hit = np.flatnonzero((a[:, 0] >= ep.t_onset - 0.5)
                             & ((a[:, 1] > travel / 1e3) | (a[:, 2] > speed / 1e3)))
        key = f"{travel:g}mm_{speed:g}mm_s"
        if not hit.size or not np.isfinite(ep.t_onset):
            out[key] = None
            continue
        t = a[hit[0], 0]
        i = min(int(np.searchsorted(ep.tick_t, t)), len(ep.tips_xy) - 1)
        out[key] = {"t_after_onset_s": float(t - ep.t_onset),
                    "foot_travel_mm": float(np.linalg.norm(ep.tips_xy[i] - ep.tips_xy[i0]) * 1e3)}
    return out


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         jobs: Annotated[int, typer.Option(help="Worker processes.")] = 2,
         out: OutOption = OUT) -> None:
    global _SETUP
    config = load_config(config_path)
    cache = load(artefact)
    _SETUP = setup_for(config, build_robot(config), cache).with_footholds()
    import multiprocessing as mp

    plain_args = [(n, s) for n, seeds in PLAIN_SEEDS.items() for s in seeds]
    slip_args = [(leg, k) for leg in config.robot.legs for k in TUNING_TRIALS]
    with mp.get_context("fork").Pool(jobs) as pool:
        plain = pool.map(_plain, plain_args)
        slips = pool.map(_slip, slip_args)
    summary = {}
    for travel, speed in CANDIDATES:
        key = f"{travel:g}mm_{speed:g}mm_s"
        hits = [s[key] for s in slips if s[key] is not None]
        mm = [h["foot_travel_mm"] for h in hits]
        summary[key] = {
            "slips": len(slips), "never_flagged": len(slips) - len(hits),
            "flagged_before_onset": sum(h["t_after_onset_s"] < 0 for h in hits),
            "foot_travel_median_mm": float(np.median(mm)) if mm else None,
            "foot_travel_max_mm": float(np.max(mm)) if mm else None,
            "plain_runs_over": {f"x{n:g} noise": sum(
                1 for p in plain if p["noise"] == n
                and (p["travel_max_mm"] > travel or p["speed_max_mm_s"] > speed))
                for n in PLAIN_SEEDS}}
    payload = {"what": __doc__.split("\n\n")[0], "machine": machine(), "stream": "tuning",
               "configured": {"track_travel_mm": config.runtime.track_travel * 1e3,
                              "track_speed_mm_s": config.runtime.track_speed * 1e3,
                              "track_rate_samples": config.runtime.track_rate_samples},
               "plain": plain, "slips": slips, "candidates": summary}
    path = write_json(out, "tracker_limits.json", payload)
    for p in plain:
        print(f"plain x{p['noise']:g} seed {p['seed']}: travel max {p['travel_max_mm']:.1f} "
              f"mm (p99.9 {p['travel_p999_mm']:.1f}), speed max {p['speed_max_mm_s']:.0f} "
              f"mm/s (p99.9 {p['speed_p999_mm_s']:.0f})")
    for key, s in summary.items():
        print(f"{key}: slips flagged at median {s['foot_travel_median_mm']:.1f} mm "
              f"(max {s['foot_travel_max_mm']:.1f}), never {s['never_flagged']}, "
              f"before onset {s['flagged_before_onset']}; plain runs over {s['plain_runs_over']}")
    print(f"wrote {path}")


if __name__ == "__main__":
    app()
