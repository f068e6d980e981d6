"""The ROS 2 node's parameters, declared once: the node's own (:class:`NodeParams`, a table of
:class:`~hexrun.config.param.Param`) and the ``[runtime]`` keys as ``runtime.KEY``. The node
declares them from here, reads them back through the config's own readers (so a ROS
parameter is checked exactly as the same key in a TOML), and docs/ros2.md's parameter tables
are rendered from here (:func:`parameter_tables`). No rclpy here: plain values in, one
:class:`~hexrun.errors.ConfigError` out.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hexrun.config import RUNTIME_KEYS, RuntimeConfig, param, params_of
from hexrun.config.docs import markdown_table
from hexrun.config.param import BOOLEAN, STRING, read_params
from hexrun.config.runtime import runtime_from_dict
from hexrun.config.table import Problems, Table, read_toml
from hexrun.errors import ConfigError
from hexrun.ros.messages import IMU_FRAMES

RUNTIME_PREFIX = "runtime."
"""The ``[runtime]`` keys are the node's parameters ``runtime.KEY`` (in a YAML parameter file,
a ``runtime:`` mapping under ``ros__parameters``)."""


@dataclass(frozen=True)
class NodeParams:
    """The node's own parameters (an empty string stands for "not given" where there is no
    default value)."""

    artefact: str = param("artefact", "the cache built by `hexcache build` (HDF5)",
                          kind=STRING, unit_text="path")
    config: str | None = param(
        "config", "a hexstab TOML whose `[runtime]` table gives the `runtime.*` defaults",
        kind=STRING, unit_text="path", default=None, default_text="none")
    joint_topic: str = param("joint_topic", "sensor_msgs/JointState input (sensor-data QoS)",
                             kind=STRING, unit_text="topic", default="/joint_states")
    imu_topic: str = param("imu_topic", "sensor_msgs/Imu input (sensor-data QoS)",
                           kind=STRING, unit_text="topic", default="/imu/data")
    path_done_topic: str | None = param(
        "path_done_topic", "std_msgs/Header reports of the executor that a recovery path is "
        "done (reliable QoS); none: a path counts as done its planned duration after the "
        "decision", kind=STRING, unit_text="topic", default=None, default_text="none")
    imu_frame: str = param("imu_frame", "`flu`: REP-103; `frd`: an NED/FRD AHRS, converted "
                           "(docs/frames.md)", kind=STRING, choices=IMU_FRAMES, default="flu")
    allow_extra_joints: bool = param(
        "allow_extra_joints", "ignore joints the robot model does not have", kind=BOOLEAN,
        default=False)
    event_log: str | None = param(
        "event_log", "a JSON-lines file the stabiliser's events are appended to", kind=STRING,
        unit_text="path", default=None, default_text="none")
    hardware_id: str | None = param(
        "hardware_id", "`hardware_id` of the `~/status` messages", kind=STRING,
        default=None, default_text="the URDF's robot name")
    gait: str = param("gait", "the gait the phase of a `resume` belongs to, passed on in "
                      "`~/gait_command`", kind=STRING, default="tripod")


NODE_PARAMS = params_of(NodeParams)
"""The node's own parameters, in declaration order."""
_UNSET_IF_EMPTY = frozenset(p.key for p in NODE_PARAMS
                            if p.kind == STRING and (p.default is None or p.required))


def ros_value(value: Any) -> Any:
    """A default as a ROS parameter holds it (an empty string for a path that is not given,
    or a ``[runtime]`` length left to the robot: set it as a double)."""
    return "" if value is None else value


def runtime_shown(config: RuntimeConfig | None = None) -> dict[str, Any]:
    """``runtime.KEY`` -> the value of ``config`` (default: RuntimeConfig()) in the TOML's
    units: what the node declares. Shown values only: :func:`runtime_from_parameters` uses
    the TOML's own values for the parameters that were not given."""
    cfg = config or RuntimeConfig()
    out = {}
    for name, (key, scale) in RUNTIME_KEYS.items():
        v = getattr(cfg, name)
        out[RUNTIME_PREFIX + key] = v * scale if scale != 1.0 and v is not None else v
    return out


def node_params(values: Mapping[str, Any]) -> NodeParams:
    """The node's own parameters, checked as a config table (every problem at once).

    Raises:
        ConfigError: a missing artefact, a bad value or a value of the wrong type.
    """
    data = {k: v for k, v in values.items() if not (k in _UNSET_IF_EMPTY and v == "")}
    problems = Problems("ROS parameters")
    table = Table(data, "", problems)
    fields = read_params(table, NODE_PARAMS)
    problems.raise_if_any()
    return NodeParams(**fields)


def runtime_from_parameters(config: str | None, given: Mapping[str, Any]) -> RuntimeConfig:
    """The runtime config: the ``[runtime]`` table of ``config`` (a TOML; None: none) with the
    ``runtime.KEY`` parameters that were ``given`` (name -> value) put over it, read by the
    config's own reader. The parameters that were not given keep the TOML's values exactly,
    so the node runs the config ``hexcache replay`` reads from the same file.

    Raises:
        ConfigError: an unreadable config, or a bad value (named ``runtime.KEY``).
    """
    table = dict(read_toml(Path(config)).get("runtime", {})) if config else {}
    for name, value in given.items():
        table[name.removeprefix(RUNTIME_PREFIX)] = value
    return runtime_from_dict(table, source=f"{config} and ROS parameters" if config
                             else "ROS parameters")


def unknown_parameter(given: Mapping[str, Any]) -> ConfigError | None:
    """A problem naming the first parameter of ``given`` (name -> value) that the node does
    not declare, with the closest declared name; None when all are known."""
    known = [p.key for p in NODE_PARAMS] + list(runtime_shown())
    standard = ("use_sim_time", "qos_overrides.", "start_type_description_service")
    for name, value in given.items():
        if name in known or name.startswith(standard):
            continue
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"'{close[0]}'" if close else "one of " + ", ".join(p.key for p in NODE_PARAMS)
        return ConfigError(name, value, f"a parameter of the node, such as {hint}",
                           unknown=True)
    return None


def ros_type(value: Any) -> str:
    """The ROS parameter type of a declared default."""
    return {bool: "bool", int: "integer", float: "double", str: "string"}[type(value)]


def parameter_tables() -> dict[str, str]:
    """docs/ros2.md's generated tables: the node's own parameters, and the ``runtime.*``
    parameters with their ROS types and defaults (their meaning: docs/config.md)."""
    rows = ["| parameter | ROS type | default |", "| --- | --- | --- |"]
    for name, value in runtime_shown().items():
        shown = str(value).lower() if isinstance(value, bool) else str(value)
        if isinstance(value, float):
            shown = f"{value:.10g}"
            shown += "" if any(c in shown for c in ".en") else ".0"  # a double, as written
        if value is None:  # a length derived from the robot when not given
            value, shown = 0.0, "the robot's (docs/config.md)"
        rows.append(f"| `{name}` | {ros_type(value)} | {shown} |")
    return {"node parameters": markdown_table(NODE_PARAMS),
            "runtime parameters": "\n".join(rows)}
