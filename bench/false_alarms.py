"""Today's false alarms off the recorded cycle: the gait engine's kinematic streams through
``Stabiliser``.

The robot walks with no physics and no slip (hexsim.synthetic.walk_streams: joints at 35 Hz,
a level IMU at 100 Hz) in each configured gait: straight ahead at the cycle's speed, each of
the envelope's 18 corners (held), random smooth commands within it; and a course mixing
turns, spot turns, sideways, backwards, speed changes, stops and gait switches. Every
``recover`` and every fault is a false decision. The stabiliser plans without a wall-time
cap (``plan_budget_s = 60``; its iteration limit bounds each attempt), so that the counts do
not depend on the host's load. Its paths are executed as a robot would: the gait pauses, the
path's states are the joints (the IMU the tilt they predict), and the gait continues where
it paused on ``resume``. Then slips (a stance foot sliding 60 mm outward at 0.25 m/s, on a
front and a middle leg, walking straight, turning and sideways, in each gait): detected or
not, and the foot's travel at detection.

Run: ``python bench/false_alarms.py [CONFIG ARTEFACT] [--minutes M] [--jobs 2] [--out
FOLDER]`` (about 6 min on 2 cores with the default lengths, most of it the stabiliser's
recoveries; ``--minutes 10`` walks the random commands 10 min per gait, the issue's length);
writes ``false_alarms.json``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import replace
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

from hexgait.command import Envelope, Twist
from hexgait.gaits import ring_order
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig, load_config
from hexrun.errors import HexstabError
from hexrun.geometry import quaternion_from_roll_pitch
from hexrun.model.robot import build_robot
from hexrun.stabiliser import Decision, Kind, Stabiliser
from hexsim.synthetic.sensor_streams import RATE
from hexsim.synthetic.walk_streams import (
    Leg,
    Sample,
    Slip,
    corner_schedule,
    course_schedule,
    random_schedule,
    straight_schedule,
    walk_stream,
)

STRAIGHT_S, CORNER_S, RANDOM_S = 12.0, 6.0, 24.0
SLIP_AT_S, SLIP_RUN_S = 4.0, 7.0
GIVE_UP_S = 15.0  # a recovery not resumed by then: the operator steps in
REACT_S = 1e-3  # the gait continues this long after ``resume``
_WORK: dict[str, Any] = {}


def _start(config_path: str, artefact: str) -> None:
    config = load_config(config_path)
    _WORK.update(config=config, robot=build_robot(config), cache=load(artefact))


class Feed:
    """A stream fed to a fresh stabiliser, its paths executed with the gait paused."""

    def __init__(self, config: HexstabConfig, cache: Any) -> None:
        # planning bounded by its iterations, not the wall time: a loaded host decides as an
        # idle one, and the counts are reproducible
        self.stab = Stabiliser(cache, replace(config.runtime, plan_budget=NO_WALL_CAP_S))
        self.cmap = cache.cmap
        self.kinds: Counter[str] = Counter()
        self.faults: Counter[str] = Counter()
        self.first_false: float | None = None
        self.offset = 0.0  # [s] the gait's pauses so far
        self.started = False  # both streams have arrived

    def _note(self, d: Decision, t: float) -> None:
        """Count ``d`` (at walking time ``t`` [s]: the stream's, pauses left out)."""
        self.kinds[d.kind.value] += 1
        if d.kind is Kind.FAULT:
            if not self.started and d.reason.startswith("waiting for"):
                self.kinds["fault"] -= 1
                self.kinds["start_up"] += 1
                return
            self.faults[d.reason.split(" (")[0]] += 1
        if d.kind in (Kind.RECOVER, Kind.FAULT) and self.first_false is None:
            self.first_false = t

    def sample(self, s: Sample) -> Decision:
        t = s.t + self.offset
        if s.stream == "imu":
            d = self.stab.on_imu(t, s.value)
        else:
            d = self.stab.on_joints(t, s.value)
            self.started = self.started or s.t > 0
        self._note(d, s.t)
        if d.kind is Kind.RECOVER:
            self.offset += self._execute(d, t, np.asarray(s.value), s.t) - t + REACT_S
        return d

    def _execute(self, d: Decision, t0: float, q: np.ndarray, walk_t: float) -> float:
        """Follow the paths until ``resume`` (or the give-up time); the time it ended."""
        plan = (d.plan_id, t0, d.path, d.times)
        held = q
        tj, ti = t0 + 1 / RATE["joints"], t0 + 1 / RATE["imu"]
        while min(tj, ti) < t0 + GIVE_UP_S:
            t = min(tj, ti)
            if plan is not None and t >= plan[1] + plan[3][-1]:
                done = plan[1] + float(plan[3][-1])
                held, plan = plan[2][-1], None
                self._note(self.stab.on_path_done(done), walk_t)
            if plan is not None:
                k = int(np.searchsorted(plan[3], t - plan[1], side="right")) - 1
                q = plan[2][min(max(k, 0), len(plan[2]) - 1)]
            else:
                q = held
            if tj <= ti:
                d, tj = self.stab.on_joints(t, q), tj + 1 / RATE["joints"]
            else:
                st = self.cmap.predict(np.asarray(q)[None])
                d = self.stab.on_imu(t, quaternion_from_roll_pitch(float(st.roll[0]),
                                                                  float(st.pitch[0])))
                ti += 1 / RATE["imu"]
            self._note(d, walk_t)
            if d.kind is Kind.RESUME:
                return t
            if d.kind is Kind.RECOVER and (plan is None or d.plan_id != plan[0]):
                plan = (d.plan_id, t, d.path, d.times)
        self.kinds["given_up"] += 1
        return min(tj, ti)

    def run(self, samples: Iterable[Sample]) -> float:
        """Feed every sample; the stream's length [s]."""
        t = 0.0
        for s in samples:
            self.sample(s)
            t = s.t
        return t

    def result(self) -> dict[str, Any]:
        c = self.stab.log.counts
        return {"episodes": int(c["detected"]), "recover": int(self.kinds["recover"]),
                "faults": int(self.kinds["fault"]), "fault_reasons": dict(self.faults),
                "given_up": int(self.kinds["given_up"]), "first_false_s": self.first_false,
                "paused_s": self.offset}


def _walk(job: tuple[str, str, str, float, int]) -> dict[str, Any]:
    gait, cls, name, seconds, seed = job
    config, robot, cache = _WORK["config"], _WORK["robot"], _WORK["cache"]
    env = Envelope.of(config.walk, config.gait)
    schedule: tuple[Leg, ...]
    if cls == "straight":
        schedule = straight_schedule(config.gait)
    elif cls == "corner":
        schedule = corner_schedule(env, name)
    elif cls == "random":
        schedule = random_schedule(env, seconds, seed)
    else:
        schedule = course_schedule(env, config.gait, config.walk.gaits,
                                   repeats=max(1, round(seconds / 66.0)))
        seconds = max(leg.t for leg in schedule) + 3.0
    feed = Feed(config, cache)
    feed.run(walk_stream(robot, config.walk, config.gait, schedule, seconds, first_gait=gait))
    return {"gait": gait, "class": cls, "command": name, "seconds": seconds, **feed.result()}


def _slip(job: tuple[str, str, int]) -> dict[str, Any]:
    gait, name, leg = job
    config, robot, cache = _WORK["config"], _WORK["robot"], _WORK["cache"]
    env = Envelope.of(config.walk, config.gait)
    v = 2.0 * config.gait.step_length / config.gait.period
    cmd = {"straight": Twist(v, 0, 0), "turning": Twist(0.6 * v, 0, 0.5 * env.yaw_rate),
           "sideways": Twist(0, env.sideways, 0)}[name]
    feed = Feed(config, cache)
    detected = None
    false_before = 0
    stream = walk_stream(robot, config.walk, config.gait, (Leg(0.0, cmd),), SLIP_RUN_S,
                         first_gait=gait, slip=Slip(leg, SLIP_AT_S))
    onset = None
    for s in stream:
        if s.slipping and onset is None:
            onset = s.t
        before = feed.stab.log.counts["detected"]
        d = feed.sample(s)
        if feed.stab.log.counts["detected"] > before or d.kind is Kind.RECOVER:
            if onset is None:
                false_before += 1
            elif detected is None:
                detected = {"t_after_onset_s": s.t - onset, "slid_mm": s.slid * 1e3}
                break
    return {"gait": gait, "command": name, "leg": config.robot.legs[leg], "onset_s": onset,
            "detected": detected is not None, **(detected or {}),
            "false_before_onset": false_before}


def _totals(rows: list[dict[str, Any]]) -> dict[str, Any]:
    first = [r["first_false_s"] for r in rows if r["first_false_s"] is not None]
    return {"runs": len(rows), "seconds": sum(r["seconds"] for r in rows),
            "episodes": sum(r["episodes"] for r in rows),
            "recover": sum(r["recover"] for r in rows), "faults": sum(r["faults"] for r in rows),
            "runs_with_a_false_decision": sum(r["episodes"] + r["faults"] > 0 for r in rows),
            "first_false_median_s": float(np.median(first)) if first else None,
            "paused_s": sum(r["paused_s"] for r in rows),
            "clean": [r["command"] for r in rows if r["episodes"] + r["faults"] == 0]}


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         minutes: Annotated[float | None, typer.Option(
             help="Random commands this long per gait [min] (default 0.4).")] = None,
         jobs: Annotated[int, typer.Option(help="Worker processes.")] = 2,
         out: OutOption = OUT) -> None:
    try:
        config = load_config(config_path)
        _start(str(config_path), str(artefact))
    except HexstabError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    env = Envelope.of(config.walk, config.gait)
    random_s = RANDOM_S if minutes is None else 60.0 * minutes
    gaits = config.walk.gaits
    jobs_walk = [(g, "straight", "straight", STRAIGHT_S, 0) for g in gaits]
    jobs_walk += [(g, "corner", c, CORNER_S, 0) for g in gaits for c in env.corners()]
    jobs_walk += [(g, "random", "random", random_s, 7 + k) for k, g in enumerate(gaits)]
    jobs_walk += [(gaits[0], "course", "course", max(66.0, random_s), 0)]
    ring = ring_order(_WORK["robot"].tips_nominal_in_body)
    legs = (ring[0], ring[4])  # the front-right leg and the middle-left one
    jobs_slip = [(g, c, leg) for g in gaits for c in ("straight", "turning", "sideways")
                 for leg in legs]
    import multiprocessing as mp

    with mp.get_context("fork").Pool(jobs, _start, (str(config_path), str(artefact))) as pool:
        walks = pool.map(_walk, jobs_walk, chunksize=1)
        slips = pool.map(_slip, jobs_slip, chunksize=1)
    by = {g: {cls: _totals([r for r in walks if r["gait"] == g and r["class"] == cls])
              for cls in ("straight", "corner", "random")} for g in gaits}
    by["course"] = {"course": _totals([r for r in walks if r["class"] == "course"])}
    travel = [s["slid_mm"] for s in slips if s["detected"]]
    payload = {
        "what": __doc__.split("\n\n")[0], "machine": machine(),
        "envelope": {"forward_mm_s": env.forward * 1e3, "backward_mm_s": env.backward * 1e3,
                     "sideways_mm_s": env.sideways * 1e3,
                     "yaw_rate_deg_s": math.degrees(env.yaw_rate),
                     "linear_accel_mm_s2": env.linear_accel * 1e3,
                     "yaw_accel_deg_s2": math.degrees(env.yaw_accel), "stance_s": env.stance_s},
        "lengths_s": {"straight": STRAIGHT_S, "corner": CORNER_S, "random": random_s},
        "by_gait_and_class": by, "total": _totals(walks), "runs": walks,
        "slips": slips,
        "slip_summary": {"slips": len(slips), "detected": len(travel),
                         "slid_at_detection_median_mm": float(np.median(travel))
                         if travel else None,
                         "slid_at_detection_max_mm": float(np.max(travel)) if travel else None,
                         "false_before_onset": sum(s["false_before_onset"] for s in slips)}}
    path = write_json(out, "false_alarms.json", payload)
    for g, classes in by.items():
        for cls, t in classes.items():
            first = t["first_false_median_s"]
            print(f"{g:7s} {cls:9s} {t['runs']:3d} runs {t['seconds']:6.0f} s: "
                  f"{t['episodes']:4d} episodes, {t['recover']:5d} recover, "
                  f"{t['faults']:3d} faults ({t['runs_with_a_false_decision']} runs with one"
                  + (f", the first after {first:.2f} s (median)" if first is not None else "")
                  + ")")
    s = payload["slip_summary"]
    print(f"slips: {s['detected']} of {s['slips']} detected, slid "
          f"{s['slid_at_detection_median_mm']} mm (median) at detection")
    print(f"wrote {path}")


if __name__ == "__main__":
    app()
