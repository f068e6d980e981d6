"""The stabiliser in another process, over ROS 2: :class:`RemoteStabiliser` answers the
simulated robot's controller (:class:`~hexsim.control.controller.Controller`) as the
in-process :class:`~hexrun.stabiliser.Stabiliser` does, by sending each sample to hexrun's
node through a :class:`~hexsim.ros2.link.StabiliserLink` and turning the statuses and
trajectories that come back into :class:`~hexrun.decision.Decision` objects. The node runs
with ``path_done_topic`` set (the executor's reports) and an event log, which is the log the
episode's metrics read.

A decision carries what the status says (kind, time, reason, phase, plan id, the detection's
time and counts, whether it detected a slip, the states its planning attempt checked) and,
for a new plan, the trajectory's positions and times as the path: with
``servo_stiffness_nm_rad`` set the trajectory carries the servo command instead, which the
link cannot tell from the path, so :class:`RemoteFactory` refuses it.
"""

from __future__ import annotations

import json
import math
import signal
from pathlib import Path
from typing import Any

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.config import RUNTIME_KEYS, RuntimeConfig
from hexrun.decision import AttemptReport, Decision, Kind, Mode
from hexrun.errors import ConfigError, SimulationError
from hexrun.recovery.clock import Clock
from hexrun.stabiliser import Stabiliser
from hexsim.ros2.link import StabiliserLink, on_the_wire
from hexsim.ros2.process import NodeProcess, domain_id

PATH_DONE_TOPIC = "/hexstab/path_done"


class _NodeLog:
    """The node's event log, read from its JSON-lines file (``events``) when asked."""

    def __init__(self, path: Path) -> None:
        self.path = path

    @property
    def events(self) -> list[dict[str, Any]]:
        if not self.path.exists():
            return []
        with self.path.open(encoding="utf-8") as f:
            return [json.loads(line) for line in f if line.strip()]


class RemoteStabiliser:
    """hexrun's node, started as a process, behind the Stabiliser's calls.

    Args:
        cache_path: the artefact file. config_path: the TOML whose ``[runtime]`` the node
            reads. overrides: ``runtime.KEY`` -> value put over it.
        folder: the node's parameter file, output and event log.

    Attributes:
        link: the DDS link (its ``latencies`` are the message-to-status times).
        warm: the level IMU samples stamped in the second before 0 that the node took
            before the episode (:meth:`~hexsim.ros2.link.StabiliserLink.warm_up`): an
            in-process run to compare with is given the same (:class:`WarmedFactory`).
    """

    def __init__(self, cache_path: Path, config_path: Path, overrides: dict[str, Any],
                 folder: Path, joint_names: tuple[str, ...]) -> None:
        domain = domain_id()
        self.events_path = folder / "events.jsonl"
        self.events_path.unlink(missing_ok=True)  # the node appends: this run's events only
        self.log = _NodeLog(self.events_path)
        self.node = NodeProcess(folder, {
            "artefact": str(cache_path), "config": str(config_path),
            "path_done_topic": PATH_DONE_TOPIC, "event_log": str(self.events_path),
            **overrides}, domain)
        try:
            self.link = StabiliserLink(domain, joint_names, path_done_topic=PATH_DONE_TOPIC)
            self.link.wait_for_node(self.node)
            self.warm = self.link.warm_up(self.node, 0.0)
        except BaseException:
            self.node.kill()
            raise
        self._closed = False
        self._mode = Mode.WALKING
        self._plans: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    # the Stabiliser's calls -------------------------------------------------------------
    def on_joints(self, t: float, q: Any) -> Decision:
        return self._call("joints", t, np.asarray(q, dtype=float))

    def on_imu(self, t: float, quat_wxyz: Any) -> Decision:
        return self._call("imu", t, tuple(float(v) for v in quat_wxyz))

    def on_path_done(self, t: float) -> Decision:
        return self._call("path_done", t, None)

    @property
    def mode(self) -> Mode:
        return self._mode

    @property
    def recovering(self) -> bool:
        return self._mode is not Mode.WALKING

    def close(self) -> None:
        """Stop the node (SIGINT: exit code 0) and the link (again: nothing).

        Raises:
            SimulationError: the node did not exit with code 0.
        """
        if self._closed:
            return
        self._closed = True
        try:
            if self.node.running():
                code = self.node.stop(signal.SIGINT)
                if code != 0:
                    raise SimulationError(f"the node exited with {code}: "
                                          f"{self.node.stderr()[-500:]}")
        finally:
            self.node.kill()
            self.link.close()

    # ------------------------------------------------------------------------------------
    def _call(self, kind: str, t: float, value: Any) -> Decision:
        statuses = self.link.call(self.node, kind, t, value)
        s = statuses[-1]
        self._mode = Mode(s["mode"])
        return self._decision(s)

    def _decision(self, s: dict[str, Any]) -> Decision:
        kind = Kind(s["kind"])
        plan_id = int(s["plan_id"])
        path = times = None
        if kind is Kind.RECOVER:
            if plan_id not in self._plans:  # the n-th new plan is the n-th trajectory
                msg = self.link.trajectories[len(self._plans)]
                self._plans[plan_id] = (
                    np.array([list(p.positions) for p in msg.points], dtype=float),
                    np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                              for p in msg.points], dtype=float))
            path, times = self._plans[plan_id]
        states = s.get("states_checked", "")
        calls = int(s["planning_calls"])
        attempt = AttemptReport("", int(states), 0, 0.0, False, calls) if states else None
        return Decision(kind, float(s["t"]), path=path, times=times, plan_id=plan_id,
                        phase=float(s["phase"]) if s["phase"] else None, reason=s["reason"],
                        t_detect=float(s["t_detect"]) if s["t_detect"] else math.nan,
                        planning_calls=calls, executed_paths=int(s["executed_paths"]),
                        terminal=s["terminal"] == "true", attempt=attempt,
                        detected=s["detected"] == "true")


class RemoteFactory:
    """What the controller calls instead of ``Stabiliser(cache, runtime)``: a node whose
    runtime is ``config_path``'s ``[runtime]`` with the fields the controller changed (the
    mode, the seed, the planning cap) given as ``runtime.KEY`` parameters. Each call starts
    a node of its own (in ``folder/node<n>``).

    Attributes:
        made: the stabilisers made, in order (their links' latencies, their nodes' logs).
    """

    def __init__(self, cache_path: Path, config_path: Path, folder: Path) -> None:
        from hexrun.config import load_config

        self.cache_path, self.config_path, self.folder = cache_path, config_path, folder
        # resolved as the controller's (lengths it leaves out derived from the stance); the
        # node derives the same ones from the artefact's stored stance
        self.base = load_config(config_path).runtime
        self.made: list[RemoteStabiliser] = []

    def __call__(self, cache: StableCache, runtime: RuntimeConfig, *,
                 clock: Clock | None = None) -> RemoteStabiliser:
        """``clock`` is not used: a clock cannot cross into the node's process, which plans
        by its own wall time (lift its cap, ``plan_budget_s``, for runs to compare).

        Raises:
            ConfigError: ``servo_stiffness_nm_rad`` is set (see the module docstring), or
                the controller changed a key written in other units than SI.
        """
        if runtime.servo_stiffness:
            raise ConfigError("runtime.servo_stiffness_nm_rad", runtime.servo_stiffness,
                              "0 for a run over ROS 2 (the trajectory carries the command)")
        overrides = {}
        for name, (key, scale) in RUNTIME_KEYS.items():
            if getattr(runtime, name) != getattr(self.base, name):
                if scale != 1.0:
                    raise ConfigError(f"runtime.{key}", getattr(runtime, name),
                                      "its value in the config for a run over ROS 2")
                overrides[f"runtime.{key}"] = getattr(runtime, name)
        self.made.append(RemoteStabiliser(
            self.cache_path, self.config_path, overrides,
            self.folder / f"node{len(self.made) + 1}", cache.joint_names))
        return self.made[-1]


class WarmedFactory:
    """hexrun's stabiliser in process, first fed ``warm`` (t [s], "imu", quaternion)
    samples: the in-process run that sees what a :class:`RemoteStabiliser`'s node saw."""

    def __init__(self, warm: list[tuple[float, str, Any]]) -> None:
        self.warm = warm

    def __call__(self, cache: StableCache, runtime: RuntimeConfig, *,
                 clock: Clock | None = None) -> Stabiliser:
        stab = Stabiliser(cache, runtime, clock=clock)
        for t, _, quat in self.warm:
            stab.on_imu(on_the_wire(t), quat)
        return stab


def close_all(factory: RemoteFactory) -> None:
    """Stop every node ``factory`` made that still runs (an episode that raised)."""
    for stab in factory.made:
        stab.close()
