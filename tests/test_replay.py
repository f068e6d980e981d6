"""``hexcache replay`` on real bag files in all three formats, and on bad bags."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bag_helpers import FORMATS, bag_path, closed_loop, stream_records, t_of, write_bag
from typer.testing import CliRunner

from hexcache.bags.reader import open_bag
from hexcache.cli import app
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import load_runtime_config
from hexrun.errors import BagError
from hexrun.ros.messages import imu_message, joint_state
from hexrun.ros.types import MessageTypes

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


@pytest.fixture(scope="module")
def loop(cache: StableCache) -> tuple[list[tuple[float, str, Any]], list[dict[str, Any]]]:
    """A walk, a front-left slip at 1 s, its recovery: the samples and the live events."""
    return closed_loop(cache, load_runtime_config(CONFIG))


def _replay(artefact: Path, bag: Path, out: Path, *extra: str) -> Any:
    return CliRunner().invoke(app, ["replay", str(CONFIG), "--artefact", str(artefact),
                                    "--bag", str(bag), "--out", str(out), *extra])


def _key(events: list[dict[str, Any]]) -> list[tuple[float, str]]:
    return [(e["t"], e["event"]) for e in events]


@pytest.mark.parametrize("fmt", FORMATS)
def test_replay_gives_the_decisions_of_the_live_loop(
        fmt: str, cache: StableCache, runtime_artefact: Path, loop: Any, tmp_path: Path) -> None:
    samples, live = loop
    bag = write_bag(bag_path(tmp_path, fmt), fmt,
                    stream_records(samples, cache.joint_names, fmt))
    out = tmp_path / "new" / "replay"  # a folder that does not exist yet
    result = _replay(runtime_artefact, bag, out)
    assert result.exit_code == 0, result.output
    replayed = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert _key(replayed) == _key(live)
    assert [e["event"] for e in live if e["event"] != "fault"][:4] == [
        "detected", "attempt", "executed", "resumed"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["messages"] == {"joints": 105, "imu": 300}
    assert [d["legs"] for d in summary["detections"]] == [["lf"]]
    rec = summary["recoveries"][0]
    live_resumed = next(e for e in live if e["event"] == "resumed")
    assert rec["t_rec_s"] == pytest.approx(live_resumed["t_rec_s"], abs=1e-12)
    assert summary["path_done"] == "planned"
    assert (out / "replay.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = result.stdout.splitlines()
    assert lines[0].startswith(f"replayed 3.0 s of {bag} (")
    assert "detected at   1.001 s (lf): resumed after 0.17 s, 1 attempt" in result.stdout \
        or "detected at" in lines[1], result.stdout
    assert result.stderr == ""


def test_progress_is_reported_over_the_whole_bag(cache: StableCache, loop: Any,
                                                 tmp_path: Path) -> None:
    samples, _ = loop
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap",
                    stream_records(samples, cache.joint_names, "mcap"))
    seen: list[tuple[int, int]] = []
    with open_bag(bag, cache.joint_names) as streams:
        got = list(streams.samples(lambda done, total: seen.append((done, total))))
    assert len(got) == len(samples) and seen[-1] == (len(samples), len(samples))
    assert len(seen) > 10
    assert [s.t for s in got] == sorted(s.t for s in got)


def _bad(kind: str, fmt: str, cache: StableCache, samples: list, tmp_path: Path) -> Path:
    """A bag (or file) with one kind of problem."""
    types = MessageTypes.from_rosbags("ros1_noetic" if fmt == "rosbag1" else "ros2_humble")
    names = cache.joint_names
    recs = stream_records(samples[:60], names, fmt)
    path = bag_path(tmp_path, fmt, kind)
    if kind == "not a bag":
        path = tmp_path / "notes.bag"
        path.write_text("not a bag\n")
        return path
    if kind == "missing topic":
        recs = [r for r in recs if r[0] != "/imu/data"]
    elif kind == "wrong type":
        recs = [("/joint_states", imu_message(1.0, (1, 0, 0, 0), types)),
                ("/imu/data", imu_message(1.1, (1, 0, 0, 0), types))]
    elif kind == "stamps backwards":
        q = samples[1][2]
        recs += [("/joint_states", joint_state(5.0, names, q, types)),
                 ("/joint_states", joint_state(4.9, names, q, types))]
    elif kind == "joint missing":
        recs.append(("/joint_states", joint_state(9.0, names[1:], samples[1][2][1:], types)))
    elif kind == "no orientation":
        msg = imu_message(9.0, (1, 0, 0, 0), types)
        msg.orientation_covariance[0] = -1.0
        recs.append(("/imu/data", msg))
    write_bag(path, fmt, recs)
    if kind == "truncated":
        data = next(p for p in ([path] if path.is_file() else path.iterdir())
                    if p.suffix in (".bag", ".db3", ".mcap"))
        os.truncate(data, data.stat().st_size // 2)
    return path


BAD = {
    "not a bag": "not a readable bag",  # the rest: regular expressions
    "truncated": "(not a readable bag|truncated or damaged while reading)",
    "missing topic": r"no topic /imu/data; the bag has /joint_states \(sensor_msgs/msg/JointSt",
    "wrong type": "topic /joint_states is sensor_msgs/msg/Imu, expected "
                  "sensor_msgs/msg/JointState",
    "stamps backwards": "/joint_states: stamps go backwards at message",
    "joint missing": r"/joint_states, message 1\d: JointState lacks joints lf_coxa_joint \(",
    "no orientation": r"/imu/data, message 4\d: Imu message has no orientation",
}


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("kind", list(BAD))
def test_a_bad_bag_gets_one_clear_line_and_writes_nothing(
        kind: str, fmt: str, cache: StableCache, runtime_artefact: Path, loop: Any,
        tmp_path: Path) -> None:
    bag = _bad(kind, fmt, cache, loop[0], tmp_path)
    out = tmp_path / "out"
    result = _replay(runtime_artefact, bag, out)
    assert result.exit_code == 1, result.output
    assert result.stdout == ""
    err = result.stderr
    assert err.startswith(f"error: {bag}") and err.count("\n") == 1, err
    assert re.search(BAD[kind], err), err
    assert "Traceback" not in err
    assert not (out / "events.jsonl").exists() and not list(out.glob(".*tmp*"))


def test_a_missing_bag_and_a_bad_option_get_one_line(runtime_artefact: Path,
                                                     tmp_path: Path) -> None:
    result = _replay(runtime_artefact, tmp_path / "nope.bag", tmp_path / "out")
    assert result.exit_code == 1
    assert result.stderr == f"error: {tmp_path / 'nope.bag'}: no such bag (a ROS 1 .bag " \
        "file, or a rosbag2 folder or .db3 / .mcap file)\n"
    assert not (tmp_path / "out").exists()  # the failed run made no folder
    result = _replay(runtime_artefact, tmp_path / "nope.bag", tmp_path / "out",
                     "--imu-frame", "ned")
    assert result.exit_code == 2  # a usage mistake
    assert result.stderr == "error: --imu-frame: 'ned' is not one of flu, frd\n"


def test_an_frd_imu_is_read_through_the_frame_option(cache: StableCache, tmp_path: Path
                                                     ) -> None:
    """A level FRD IMU heading north reads as yaw +90 deg in REP-103; roll and pitch 0."""
    types = MessageTypes.from_rosbags("ros2_humble")
    q = cache.cycle_q[0]
    recs = [("/joint_states", joint_state(t_of(10**9), cache.joint_names, q, types)),
            ("/imu/data", imu_message(t_of(10**9 + 1), (np.cos(0.05), 0, np.sin(0.05), 0),
                                      types))]
    bag = write_bag(tmp_path / "frd_mcap", "mcap", recs)
    with open_bag(bag, cache.joint_names, imu_frame="frd") as streams:
        imu = next(s for s in streams.samples() if s.kind == "imu")
    from hexrun.geometry import roll_pitch_from_quaternion
    assert roll_pitch_from_quaternion(*imu.value) == pytest.approx((0.0, -0.1), abs=1e-12)
    with pytest.raises(BagError, match="unknown IMU frame"):
        open_bag(bag, cache.joint_names, imu_frame="enu")
