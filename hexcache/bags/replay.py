"""``hexcache replay``: a bag's sensor streams through hexrun's Stabiliser, as on the robot. The
joint and IMU messages go to one :class:`~hexrun.stabiliser.Stabiliser` in header-stamp order
(:class:`~hexrun.ros.feed.StabiliserFeed`); a recovery path counts as executed when the bag's
path-done topic says so, or else its planned duration after the decision. Written into the
output folder, each file atomically: ``events.jsonl`` (the stabiliser's own event log),
``summary.json``, ``plans.json`` (every recovery path handed out, as the ROS 2 node publishes
it on ``~/joint_trajectory``) and ``replay.png`` (roll and pitch with the detection and recovery
bands)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexcache.bags.reader import (
    DEFAULT_IMU_TOPIC,
    DEFAULT_JOINT_TOPIC,
    DEFAULT_PATH_DONE_TOPIC,
    Progress,
    open_bag,
    require_rosbags,
)
from hexcache.output import atomic_output, prepare_folder
from hexrun.artefact.cache import StableCache
from hexrun.config import RuntimeConfig
from hexrun.events import EventLog
from hexrun.geometry import roll_pitch_from_quaternion
from hexrun.ros.feed import StabiliserFeed
from hexrun.stabiliser import Decision, Kind, Stabiliser

EVENTS, SUMMARY, PLANS, FIGURE = "events.jsonl", "summary.json", "plans.json", "replay.png"


@dataclass(frozen=True)
class ReplayOptions:
    """Which topics to read and how.

    Attributes:
        joint_topic, imu_topic: sensor_msgs/JointState and sensor_msgs/Imu topics.
        path_done_topic: std_msgs/Header topic of path-done reports (used when present).
        imu_frame: ``"flu"`` (REP-103) or ``"frd"`` (NED/FRD AHRS).
        allow_extra: ignore joints the artefact's model does not have.
        plot: write the figure (needs matplotlib).
    """

    joint_topic: str = DEFAULT_JOINT_TOPIC
    imu_topic: str = DEFAULT_IMU_TOPIC
    path_done_topic: str = DEFAULT_PATH_DONE_TOPIC
    imu_frame: str = "flu"
    allow_extra: bool = False
    plot: bool = True


@dataclass(frozen=True)
class ReplayReport:
    """What a replay found and wrote.

    Attributes:
        summary: the content of summary.json.
        files: name -> path written.
    """

    summary: dict[str, Any]
    files: dict[str, Path]


def replay_bag(cache: StableCache, runtime: RuntimeConfig, bag: str | Path, out: str | Path,
               options: ReplayOptions | None = None, *,
               progress: Progress | None = None) -> ReplayReport:
    """Replay ``bag`` through a new Stabiliser and write the event log, summary and figure.

    Raises:
        BagError: the bag cannot be used (nothing is written then).
        OutputError: the output folder cannot be made or written.
    """
    opts = options or ReplayOptions()
    require_rosbags()
    folder = prepare_folder(Path(out))
    if opts.plot:
        from hexcache.bags.figure import require_matplotlib
        require_matplotlib()
    files = {"events": folder / EVENTS, "summary": folder / SUMMARY, "plans": folder / PLANS}
    with atomic_output(files["events"]) as tmp_events, \
            open_bag(bag, cache.joint_names, joint_topic=opts.joint_topic,
                     imu_topic=opts.imu_topic, path_done_topic=opts.path_done_topic,
                     imu_frame=opts.imu_frame, allow_extra=opts.allow_extra) as streams:
        stab = Stabiliser(cache, runtime, log=EventLog(tmp_events))
        reported = "path_done" in streams.topics
        feed = StabiliserFeed(stab, path_done="reported" if reported else "planned")
        imu_t: list[float] = []
        imu_rp: list[tuple[float, float]] = []
        first = math.nan
        plans = _Plans(cache.joint_names)
        try:
            for s in streams.samples(progress):
                if math.isnan(first):
                    first = s.t
                if s.kind == "joints":
                    plans.note(feed.joints(s.t, s.value))
                elif s.kind == "imu":
                    plans.note(feed.imu(s.t, s.value))
                    imu_t.append(s.t)
                    imu_rp.append(roll_pitch_from_quaternion(*s.value))
                else:
                    plans.note([feed.path_done(s.t)])
        finally:
            stab.close()
        summary = _summary(streams, feed, _read_events(tmp_events), dict(stab.log.counts),
                           first, imu_t, runtime)
    with atomic_output(files["summary"]) as tmp:
        tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    with atomic_output(files["plans"]) as tmp:
        tmp.write_text(json.dumps(plans.plans) + "\n", encoding="utf-8")
    if opts.plot:
        from hexcache.bags.figure import plot_replay
        files["figure"] = plot_replay(folder / FIGURE, np.array(imu_t), np.array(imu_rp),
                                      summary, (cache.constraints.roll_limit,
                                                cache.constraints.pitch_limit))
    return ReplayReport(summary, files)


class _Plans:
    """The recovery paths handed out, each once, as the ROS 2 node's JointTrajectory carries
    them: t [s] of the decision, plan_id, the joint names, the points' positions (the
    decision's ``command`` when it has one, else its ``path``) [rad] and times from the
    start [s]."""

    def __init__(self, joint_names: tuple[str, ...]) -> None:
        self.joint_names = list(joint_names)
        self.plans: list[dict[str, Any]] = []
        self._plan_id = 0

    def note(self, decisions: list[Decision]) -> None:
        for d in decisions:
            if d.kind is Kind.RECOVER and d.plan_id != self._plan_id and d.path is not None:
                self._plan_id = d.plan_id
                positions = d.path if d.command is None else d.command
                self.plans.append({"t": d.t, "plan_id": d.plan_id,
                                   "joint_names": self.joint_names,
                                   "positions": np.asarray(positions).tolist(),
                                   "times": np.asarray(d.times).tolist()})


def _read_events(path: Path) -> list[dict[str, Any]]:
    """The detection, resume and fault events of the log just written (JSON only)."""
    keep = ("detected", "resumed", "fault")
    with path.open(encoding="utf-8") as f:
        return [e for e in map(json.loads, f) if e["event"] in keep]


def _summary(streams: Any, feed: StabiliserFeed, events: list[dict[str, Any]],
             counts: dict[str, int], t0: float, imu_t: list[float],
             runtime: RuntimeConfig) -> dict[str, Any]:
    """The summary (times on the sensors' clock; ``t0`` is the first sample's stamp)."""
    detected = [e for e in events if e["event"] == "detected"]
    resumed = [e for e in events if e["event"] == "resumed"]
    recoveries = []
    for d in detected:
        r = next((e for e in resumed if e["t"] >= d["t"]), None)
        recoveries.append({"t_detect": d["t"], "t_resumed": None if r is None else r["t"],
                           "t_rec_s": None if r is None else r["t_rec_s"],
                           "attempts": None if r is None else r["attempts"]})
    faults = [e for e in events if e["event"] == "fault"]
    start = _start_up(faults, detected)
    span = (imu_t[-1] - imu_t[0]) if len(imu_t) > 1 else math.nan
    return {
        "bag": str(streams.path), "format": streams.format, "topics": streams.topics,
        "messages": streams.counts, "t0": t0,
        "duration_s": float(streams.end - streams.start),
        "imu_rate_hz": (len(imu_t) - 1) / span if span > 0 else None,
        "mode": runtime.mode, "seed": runtime.seed,
        "path_done": feed.mode,
        "decisions": feed.counts, "events": counts,
        "detections": [{"t": d["t"], "legs": d["legs"], "angles": d["angles"],
                        **{k: d[k] for k in ("by", "tracking_legs") if k in d}}
                       for d in detected],
        "recoveries": recoveries,
        "start_up": {"count": len(start), "until": start[-1]["t"] if start else None,
                     "reasons": sorted({f["reason"] for f in start})},
        "faults": {"count": counts.get("fault", 0) - len(start),
                   "first": [{"t": f["t"], "reason": f["reason"]}
                             for f in faults[len(start):len(start) + 5]]},
    }


def _start_up(faults: list[dict[str, Any]],
              detected: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The leading ``waiting for ...`` faults: the stabiliser has not yet had one sample of
    each sensor, which is how every log starts (one sensor's first message comes first), not
    a problem. They end at the first other fault or the first detection."""
    first_detection = detected[0]["t"] if detected else float("inf")
    start = []
    for f in faults:
        if not f["reason"].startswith("waiting for ") or f["t"] > first_detection:
            break
        start.append(f)
    return start


def format_summary(s: dict[str, Any]) -> str:
    """Terminal lines for a replay summary (times from the first sample)."""
    m, t0 = s["messages"], s["t0"]
    how = "as reported" if s["path_done"] == "reported" else "as planned"
    lines = [f"replayed {s['duration_s']:.1f} s of {s['bag']} ({s['format']}): "
             f"{m.get('joints', 0):,} joint and {m.get('imu', 0):,} IMU messages, mode "
             f"{s['mode']}, paths done {how}"]
    for d, r in zip(s["detections"], s["recoveries"], strict=True):
        legs = list(dict.fromkeys([*d["legs"], *d.get("tracking_legs", [])]))
        what = ", ".join([*legs, *d["angles"]]) or "-"
        if d.get("by"):
            what += f"; by {' and '.join(d['by'])}"
        end = ("not recovered by the end of the bag" if r["t_resumed"] is None else
               f"resumed after {r['t_rec_s']:.2f} s, {_plural(r['attempts'], 'attempt')}")
        lines.append(f"  detected at {d['t'] - t0:7.3f} s ({what}): {end}")
    if not s["detections"]:
        lines.append("  no detection")
    w = s.get("start_up")
    if w and w["count"]:
        lines.append(f"  start-up: {' and '.join(w['reasons'])} until {w['until'] - t0:.3f} s "
                     "(normal: hexrun judges once it has a sample of each sensor)")
    f = s["faults"]
    if f["count"]:
        lines.append(f"  {_plural(f['count'], 'fault')} (the first at "
                     f"{f['first'][0]['t'] - t0:.3f} s: {f['first'][0]['reason']})")
    return "\n".join(lines)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"
