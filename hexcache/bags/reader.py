"""Reading a robot's sensor streams from a bag: ROS 1 bags and rosbag2 (sqlite3 or MCAP).
:func:`open_bag` checks the file and the topics (present, of the right message type) and
:meth:`BagStreams.samples` yields the converted samples (hexrun's adapters) merged across topics
in header-stamp order; ties keep the bag's order. Each topic's stamps must increase. Every
problem is one :class:`~hexrun.errors.BagError` naming the file and the topic."""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from hexrun.errors import BagError, MessageError
from hexrun.ros.messages import (
    IMU_FRAMES,
    JointStateAdapter,
    imu_orientation,
    stamp_to_seconds,
)

JOINT_TYPE = "sensor_msgs/msg/JointState"
IMU_TYPE = "sensor_msgs/msg/Imu"
PATH_DONE_TYPE = "std_msgs/msg/Header"
DEFAULT_JOINT_TOPIC = "/joint_states"
DEFAULT_IMU_TOPIC = "/imu/data"
DEFAULT_PATH_DONE_TOPIC = "/hexstab/path_done"
"""A std_msgs/Header whose stamp says when the executor finished a recovery path (written by
hexsim's bag writer; a robot running hexstab may record it too)."""

Progress = Callable[[int, int], None]
"""progress(messages read, messages in the selected topics)."""


class Sample(NamedTuple):
    """One converted message: ``kind`` ("joints", "imu" or "path_done"), ``t`` [s, header
    stamp], ``value`` (q (nq,) [rad], a (w, x, y, z) quaternion, or None)."""

    t: float
    kind: str
    value: Any


def require_rosbags() -> Any:
    """rosbags' AnyReader and the default type store.

    Raises:
        BagError: rosbags is not installed (with the install line).
    """
    try:
        from rosbags import highlevel
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise BagError("reading bags needs rosbags: pip install -e '.[ros]'") from exc
    return highlevel.AnyReader, get_typestore(Stores.ROS2_HUMBLE)


def bag_format(path: Path) -> str:
    """"ROS 1 bag", "rosbag2 (sqlite3)" or "rosbag2 (MCAP)", from the file names."""
    files = sorted(path.iterdir()) if path.is_dir() else [path]
    suffixes = {p.suffix for p in files}
    if ".mcap" in suffixes:
        return "rosbag2 (MCAP)"
    if ".db3" in suffixes:
        return "rosbag2 (sqlite3)"
    return "ROS 1 bag" if ".bag" in suffixes else "bag"


@dataclass
class BagStreams:
    """An open bag and the topics selected from it (use :func:`open_bag`; close it, or use
    it as a context manager).

    Attributes:
        path: the bag. format: see :func:`bag_format`.
        topics: kind -> topic name, for the kinds present.
        counts: kind -> number of messages.
        start, end: the bag's first and last log times [s].
    """

    path: Path
    format: str
    topics: dict[str, str]
    counts: dict[str, int]
    start: float
    end: float
    _reader: Any = field(repr=False)
    _connections: list[Any] = field(repr=False)
    _convert: dict[str, Callable[[Any], tuple[float, Any]]] = field(repr=False)

    def __enter__(self) -> BagStreams:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the bag."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    @property
    def total(self) -> int:
        """Messages in the selected topics."""
        return sum(self.counts.values())

    def samples(self, progress: Progress | None = None) -> Iterator[Sample]:
        """The selected topics' messages, converted, in header-stamp order.

        Raises:
            BagError: a message cannot be read or converted, or a topic's stamps do not
                increase (the message number and both stamps are named).
        """
        kinds = {c.id: k for c in self._connections for k, t in self.topics.items()
                 if c.topic == t}
        last = dict.fromkeys(self.topics.values(), -math.inf)
        streams = [self.topics[k] for k in ("joints", "imu") if k in self.topics]
        heap: list[tuple[float, int, str, Any]] = []
        seen = dict.fromkeys(self.topics.values(), 0)
        step = max(1, self.total // 200)
        n = 0
        for conn, _, raw in self._messages():
            kind, topic = kinds[conn.id], conn.topic
            seen[topic] += 1
            try:
                msg = self._reader.deserialize(raw, conn.msgtype)
                t, value = self._convert[kind](msg)
            except MessageError as exc:
                raise BagError(f"{self.path}: {topic}, message {seen[topic]}: {exc}") from exc
            except Exception as exc:  # rosbags' own errors on damaged data
                raise BagError(f"{self.path}: {topic}, message {seen[topic]} cannot be "
                               f"decoded as {conn.msgtype} ({type(exc).__name__}: {exc})"
                               ) from exc
            if not t > last[topic]:
                raise BagError(f"{self.path}: {topic}: stamps go backwards at message "
                               f"{seen[topic]} ({t:.6f} s after {last[topic]:.6f} s)")
            last[topic] = t
            heapq.heappush(heap, (t, n, kind, value))
            n += 1
            ready = min(last[s] for s in streams)  # no stream can bring an earlier stamp
            while heap and heap[0][0] <= ready:
                t0, _, k0, v0 = heapq.heappop(heap)
                yield Sample(t0, k0, v0)
            if progress is not None and n % step == 0:
                progress(n, self.total)
        while heap:
            t0, _, k0, v0 = heapq.heappop(heap)
            yield Sample(t0, k0, v0)
        if progress is not None:
            progress(n, self.total)

    def _messages(self) -> Iterator[Any]:
        it = self._reader.messages(connections=self._connections)
        while True:
            try:
                item = next(it)
            except StopIteration:
                return
            except Exception as exc:
                raise BagError(f"{self.path}: truncated or damaged while reading "
                               f"({type(exc).__name__}: {exc})") from exc
            yield item


def open_bag(path: str | Path, joint_names: Sequence[str], *,
             joint_topic: str = DEFAULT_JOINT_TOPIC, imu_topic: str | None = DEFAULT_IMU_TOPIC,
             path_done_topic: str | None = None, imu_frame: str = "flu",
             allow_extra: bool = False) -> BagStreams:
    """Open a bag and select its joint topic, IMU topic (None: joints only) and, when
    present, a path-done topic.

    Raises:
        BagError: missing or unreadable file, not a bag, truncated, a selected topic missing
            or empty, or of the wrong message type.
    """
    any_reader, default_types = require_rosbags()
    path = Path(path)
    if imu_frame not in IMU_FRAMES:
        raise BagError(f"unknown IMU frame {imu_frame!r}; one of {', '.join(IMU_FRAMES)}")
    if not path.exists():
        raise BagError(f"{path}: no such bag (a ROS 1 .bag file, or a rosbag2 folder or "
                       ".db3 / .mcap file)")
    try:
        reader = any_reader([path], default_typestore=default_types)
        reader.open()
    except Exception as exc:
        raise BagError(f"{path}: not a readable bag, or truncated ({_why(exc)})") from exc
    try:
        return _select(reader, path, joint_names, joint_topic, imu_topic, path_done_topic,
                       imu_frame, allow_extra)
    except BaseException:
        reader.close()
        raise


def _why(exc: Exception) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text if len(text) < 200 else text[:197] + "..."


def _select(reader: Any, path: Path, joint_names: Sequence[str], joint_topic: str,
            imu_topic: str | None, path_done_topic: str | None, imu_frame: str,
            allow_extra: bool) -> BagStreams:
    by_topic: dict[str, list[Any]] = {}
    for c in reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    have = ", ".join(f"{t} ({cs[0].msgtype})" for t, cs in sorted(by_topic.items())) or "none"
    wanted = {"joints": (joint_topic, JOINT_TYPE, True)}
    if imu_topic is not None:
        wanted["imu"] = (imu_topic, IMU_TYPE, True)
    if path_done_topic is not None:
        wanted["path_done"] = (path_done_topic, PATH_DONE_TYPE, False)
    topics: dict[str, str] = {}
    counts: dict[str, int] = {}
    connections: list[Any] = []
    for kind, (topic, msgtype, required) in wanted.items():
        conns = by_topic.get(topic, [])
        if not conns:
            if required:
                raise BagError(f"{path}: no topic {topic}; the bag has {have}")
            continue
        wrong = [c.msgtype for c in conns if c.msgtype != msgtype]
        if wrong:
            raise BagError(f"{path}: topic {topic} is {wrong[0]}, expected {msgtype}")
        count = sum(c.msgcount for c in conns)
        if count == 0:
            if required:
                raise BagError(f"{path}: topic {topic} has no messages")
            continue
        topics[kind], counts[kind] = topic, count
        connections.extend(conns)
    adapter = JointStateAdapter(joint_names, allow_extra=allow_extra)
    convert: dict[str, Callable[[Any], tuple[float, Any]]] = {
        "joints": adapter,
        "imu": lambda msg: imu_orientation(msg, imu_frame),
        "path_done": lambda msg: (stamp_to_seconds(msg.stamp), None),
    }
    return BagStreams(path=path, format=bag_format(path), topics=topics, counts=counts,
                      start=reader.start_time * 1e-9, end=reader.end_time * 1e-9,
                      _reader=reader, _connections=connections, _convert=convert)
