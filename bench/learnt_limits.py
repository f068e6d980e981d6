"""The tracker's learnt limits against its fixed ones, at one to three times the modelled
encoder noise, on kinematic walks without a slip and with one.

The gait engine walks with no physics (hexsim.synthetic.walk_streams: joints at 35 Hz); each
joint sample gets the config's encoder noise model (``[sim] joint_noise_deg`` times the factor,
Gaussian, then quantised to ``joint_resolution_deg``, as hexsim.world.sensors reads it) and
the IMU's roll and pitch its noise (``imu_noise_deg`` times the factor), which the heights'
contacts take as the tilt about the ground. Two trackers wired as the Stabiliser wires its
own (the cycle tracker with the motion estimate's height contacts; config kernels) judge the
same samples: one with ``track_limits = "fixed"``, one with ``"learnt"`` (learning from the
walk's first ``track_learn_cycles`` cycles). A false detection is an episode of samples the
tracker flags on a walk without a slip (after its learning, for the learnt one; from the
start, for the fixed). Walks: straight tripod, turning tripod, straight ripple and wave, and
the course (turns, spot turns, sideways, backwards, speed changes, stops, gait switches).
Slips: each leg, one stance foot sliding 60 mm at 0.25 m/s in a drawn direction after the
learning, walking straight (tripod) and turning: the foot's travel at the first flagged
sample. Every draw (noise seeds, slip directions and times) comes from the experiment's
``tuning`` seed stream under key :data:`KEY`, disjoint from every reported run
(hexsim.experiment.scenario.draws).

Run: ``python bench/learnt_limits.py [CONFIG ARTEFACT] [--walk-s 300] [--jobs 2] [--out
FOLDER]``; writes ``learnt_limits.json``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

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

from hexgait.command import Envelope, Twist
from hexrun.artefact.compat import runtime_cloud, runtime_scaled
from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.cycle import cycle_sample_dt
from hexrun.detect.limits import LearnRule
from hexrun.detect.motion import motion_of_cycle
from hexrun.detect.tracker import CycleTracker
from hexrun.errors import HexstabError
from hexrun.model.robot import build_robot
from hexsim.experiment.scenario.draws import stream_rng
from hexsim.experiment.settings import world_from_config
from hexsim.synthetic.walk_streams import Leg, Slip, course_schedule, walk_stream

KEY = 0x6C726E74  # "lrnt": the first key word of this bench's tuning-stream generators
NOISE = (1.0, 2.0, 3.0)
SLIP_AFTER_S = 5.0  # slips start this long after the learning's nominal end [s]
SLIP_RUN_S = 4.0  # and the walk goes on this long after that [s]
_WORK: dict[str, Any] = {}


def _start(config_path: str, artefact: str) -> None:
    config = load_config(config_path)
    cache = load(artefact)
    rc = runtime_scaled(cache, config.runtime)
    _WORK.update(config=config, robot=build_robot(config), cache=cache, rc=rc,
                 cmap=runtime_cloud(cache, rc)[0],
                 sensors=world_from_config(config).sensors)


class Judge:
    """A cycle tracker as the Stabiliser wires it (with the motion estimate's contacts)."""

    def __init__(self, learnt: bool) -> None:
        cache, rc, cmap = _WORK["cache"], _WORK["rc"], _WORK["cmap"]
        dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
        self.tracker = CycleTracker(
            cache.model, cache.cycle_q, travel_limit=rc.track_travel,
            speed_limit=rc.track_speed, rate_samples=rc.track_rate_samples,
            arm_samples=rc.track_arm_samples, contact_tol=cmap.support.contact_tol,
            sample_dt=dt, kernels=rc.kernels,
            learn=LearnRule(rc.track_learn_cycles, rc.track_learn_quantile,
                            rc.track_learn_margin) if learnt else None)
        self.motion = motion_of_cycle(self.tracker.schedule, cmap.constraints.centres_in_local,
                                      dt * len(cache.cycle_q))
        self.tracker.contacts = self.motion.contacts
        self.episodes = 0
        self.flagged = 0
        self._was = False
        self.t_learnt: float | None = None if learnt else 0.0
        self.peak = np.zeros(2)  # the largest travel [m] and speed [m/s] judged with limits

    def update(self, t: float, q: np.ndarray, tips: np.ndarray, roll: float,
               pitch: float) -> bool:
        self.motion.update(t, tips, roll, pitch)
        v = self.tracker.update(t, q, tips)
        if self.t_learnt is None and not v.learning:
            self.t_learnt = t
        if v.armed and not v.learning:
            np.maximum(self.peak, (v.travel.max(), v.speed.max()), out=self.peak)
        self.flagged += v.slipping
        self.episodes += v.slipping and not self._was
        self._was = v.slipping
        return v.slipping

    def limits(self) -> dict[str, float] | None:
        """The limits judged with, and (learnt) the quantiles they came from and the peaks
        after them relative to those quantiles (the margin the walk needed)."""
        if self.tracker.learning:
            return None
        lim, learner = self.tracker.limits, self.tracker.learner
        out = {"travel_mm": lim.travel * 1e3, "speed_mm_s": lim.speed * 1e3,
               "peak_travel_mm": float(self.peak[0] * 1e3),
               "peak_speed_mm_s": float(self.peak[1] * 1e3)}
        if learner is not None and learner.quantiles is not None:
            q = learner.quantiles
            out.update(quantile_travel_mm=q.travel * 1e3, quantile_speed_mm_s=q.speed * 1e3,
                       peak_over_quantile_travel=float(self.peak[0] / q.travel),
                       peak_over_quantile_speed=float(self.peak[1] / q.speed))
        return out


def _noisy(stream, noise: float, rng: np.random.Generator):
    """(t, q, tips, roll, pitch, sample) of the joint samples, with the noise model's noise
    (the latest IMU's roll and pitch)."""
    s_cfg, model = _WORK["sensors"], _WORK["cache"].model
    roll = pitch = 0.0
    for s in stream:
        if s.stream == "imu":
            roll, pitch = (float(x) for x in rng.normal(0.0, s_cfg.imu_noise * noise, 2))
            continue
        q = np.asarray(s.value) + rng.normal(0.0, s_cfg.joint_noise * noise, len(s.value))
        if s_cfg.joint_resolution > 0:
            q = np.round(q / s_cfg.joint_resolution) * s_cfg.joint_resolution
        yield s.t, q, model.tips_single(q), roll, pitch, s


def _schedule(name: str) -> tuple[tuple[Leg, ...], str]:
    config = _WORK["config"]
    env = Envelope.of(config.walk, config.gait)
    v = 2.0 * config.gait.step_length / config.gait.period
    gaits = config.walk.gaits
    if name == "course":
        return course_schedule(env, config.gait, gaits, repeats=20), gaits[0]
    gait, how = name.split("_")
    cmd = Twist(v, 0, 0) if how == "straight" else Twist(0.6 * v, 0, 0.5 * env.yaw_rate)
    return (Leg(0.0, cmd),), gait


def _learn_s() -> float:
    cache, rc = _WORK["cache"], _WORK["rc"]
    return rc.track_learn_cycles * cycle_sample_dt(cache.cycle_time, cache.cycle_period) \
        * len(cache.cycle_q)


def _walk(job: tuple[str, float, float, int]) -> dict[str, Any]:
    name, noise, seconds, index = job
    rng = stream_rng("tuning", KEY, 0, index)
    schedule, gait = _schedule(name)
    config, robot = _WORK["config"], _WORK["robot"]
    judges = {"fixed": Judge(False), "learnt": Judge(True)}
    stream = walk_stream(robot, config.walk, config.gait, schedule, seconds, first_gait=gait)
    for t, q, tips, roll, pitch, _ in _noisy(stream, noise, rng):
        for j in judges.values():
            j.update(t, q, tips, roll, pitch)
    return {"walk": name, "noise": noise, "seconds": seconds,
            **{k: {"false_detections": j.episodes, "flagged_samples": j.flagged,
                   "limits": j.limits(), "judged_from_s": j.t_learnt}
               for k, j in judges.items()}}


def _slip(job: tuple[str, float, int, int]) -> dict[str, Any]:
    name, noise, leg, index = job
    rng = stream_rng("tuning", KEY, 1, index)
    t_slip = _learn_s() + SLIP_AFTER_S + float(rng.uniform(0.0, 2.0))
    direction = float(rng.uniform(-math.pi, math.pi))
    schedule, gait = _schedule(name)
    config, robot = _WORK["config"], _WORK["robot"]
    judges = {"fixed": Judge(False), "learnt": Judge(True)}
    stream = walk_stream(robot, config.walk, config.gait, schedule, t_slip + SLIP_RUN_S,
                         first_gait=gait, slip=Slip(leg, t_slip, direction=direction))
    out: dict[str, Any] = {k: {"detected": False, "false_before_onset": 0} for k in judges}
    onset, slid = None, 0.0
    for t, q, tips, roll, pitch, s in _noisy(stream, noise, rng):
        slid = max(slid, s.slid)
        if s.slipping and onset is None:
            onset = t
            for k, j in judges.items():  # episodes before the slip: false detections
                out[k]["false_before_onset"] = j.episodes
        for k, j in judges.items():
            if j.update(t, q, tips, roll, pitch) and onset is not None \
                    and not out[k]["detected"]:
                out[k].update(detected=True, slid_mm=s.slid * 1e3, t_after_onset_s=t - onset)
    for k, j in judges.items():
        out[k]["limits"] = j.limits()
    return {"walk": name, "noise": noise, "leg": config.robot.legs[leg], "onset_s": onset,
            "direction_rad": direction, "slid_mm": slid * 1e3, **out}


def _summary(walks: list[dict], slips: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for noise in NOISE:
        row: dict[str, Any] = {}
        for k in ("fixed", "learnt"):
            w = [r for r in walks if r["noise"] == noise]
            s = [r for r in slips if r["noise"] == noise]
            slid = [r[k]["slid_mm"] for r in s if r[k]["detected"]]
            lims = [r[k]["limits"] for r in w if r[k]["limits"]]
            row[k] = {
                "walk_s": sum(r["seconds"] - (r[k]["judged_from_s"] or 0.0) for r in w),
                "false_detections": sum(r[k]["false_detections"] for r in w),
                "walks_with_a_false_detection": sum(r[k]["false_detections"] > 0 for r in w),
                "slips": len(s), "slips_detected": len(slid),
                "slid_at_detection_median_mm": float(np.median(slid)) if slid else None,
                "slid_at_detection_max_mm": float(np.max(slid)) if slid else None,
                "slips_detected_by_30_mm": sum(x <= 30.0 for x in slid),
                "slips_sliding_30_mm": sum(r["slid_mm"] >= 30.0 for r in s),
                "slips_sliding_30_mm_detected_by_30_mm": sum(
                    r["slid_mm"] >= 30.0 and r[k]["detected"] and r[k]["slid_mm"] <= 30.0
                    for r in s),
                "false_before_slip_onset": sum(r[k]["false_before_onset"] for r in s),
                "limits_travel_mm": [x["travel_mm"] for x in lims],
                "limits_speed_mm_s": [x["speed_mm_s"] for x in lims],
                **({"peak_over_quantile_max": max(max(x["peak_over_quantile_travel"],
                                                      x["peak_over_quantile_speed"])
                                                  for x in lims)} if k == "learnt" else {})}
        out[f"x{noise:g}"] = row
    return out


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         walk_s: Annotated[float, typer.Option(help="Length of each walk without a slip [s].")
                           ] = 300.0,
         jobs: Annotated[int, typer.Option(help="Worker processes.")] = 2,
         out: OutOption = OUT) -> None:
    try:
        _start(str(config_path), str(artefact))
    except HexstabError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    config, rc = _WORK["config"], _WORK["rc"]
    gaits = config.walk.gaits
    names = [f"{gaits[0]}_straight", f"{gaits[0]}_turning",
             *(f"{g}_straight" for g in gaits[1:]), "course"]
    jobs_walk = [(n, noise, walk_s, i) for i, (n, noise) in enumerate(
        (n, noise) for noise in NOISE for n in names)]
    jobs_slip = [(n, noise, leg, i) for i, (n, noise, leg) in enumerate(
        (n, noise, leg) for noise in NOISE for n in names[:2]
        for leg in range(len(config.robot.legs)))]
    import multiprocessing as mp

    with mp.get_context("fork").Pool(jobs, _start, (str(config_path), str(artefact))) as pool:
        walks = pool.map(_walk, jobs_walk, chunksize=1)
        slips = pool.map(_slip, jobs_slip, chunksize=1)
    summary = _summary(walks, slips)
    payload = {
        "what": __doc__.split("\n\n")[0], "machine": machine(),
        "stream": {"name": "tuning", "key": KEY},
        "configured": {"track_travel_mm": rc.track_travel * 1e3,
                       "track_speed_mm_s": rc.track_speed * 1e3,
                       "track_rate_samples": rc.track_rate_samples,
                       "track_learn_cycles": rc.track_learn_cycles,
                       "track_learn_quantile": rc.track_learn_quantile,
                       "track_learn_margin": rc.track_learn_margin,
                       "learn_s": _learn_s(), "kernels": rc.kernels},
        "noise_model": {"joint_noise_deg": math.degrees(_WORK["sensors"].joint_noise),
                        "joint_resolution_deg": math.degrees(_WORK["sensors"].joint_resolution),
                        "imu_noise_deg": math.degrees(_WORK["sensors"].imu_noise)},
        "summary": summary, "walks": walks, "slips": slips}
    path = write_json(out, "learnt_limits.json", payload)
    for noise, row in summary.items():
        for k, r in row.items():
            med = r["slid_at_detection_median_mm"]
            print(f"{noise} {k:6s}: {r['false_detections']:4d} false detections in "
                  f"{r['walk_s']:6.0f} s ({r['walks_with_a_false_detection']} walks); slips "
                  f"{r['slips_detected']}/{r['slips']} detected, {r['slips_detected_by_30_mm']}"
                  f" by 30 mm, median {med if med is None else round(med, 1)} mm, max "
                  f"{r['slid_at_detection_max_mm']}; false before onset "
                  f"{r['false_before_slip_onset']}")
    print(f"wrote {path}")


if __name__ == "__main__":
    app()
