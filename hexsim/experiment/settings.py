"""The simulated world and the experiment from the robot's TOML: ``[sim]``, ``[experiment]``,
``[baseline]`` and ``[scenario.NAME]``.

hexrun keeps these tables as read (``HexstabConfig.world``); this module validates them like
every other key, with hexrun's own table reader (units in the key names, every problem found
before any is reported, unknown keys named with the closest known one) and turns them into
the simulator's settings. Every key
is optional: an unset value is a generic default, and a scenario's unset sizes are derived
from the robot (:mod:`hexsim.experiment.placement`). The keys are listed in docs/config.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple, TypeVar

from hexrun.config import HexstabConfig
from hexrun.config.table import Problems, Table, unknown_keys
from hexrun.errors import ConfigError
from hexsim.control.controller import ComputeModel
from hexsim.control.pid import PidConfig
from hexsim.experiment.scenario import DEFAULT_SCENARIOS, KINDS, Scenario, Timing
from hexsim.world.config import SimConfig
from hexsim.world.sensors import SensorConfig

T = TypeVar("T")


class _Key(NamedTuple):
    """One TOML key: the settings field it sets, how it is read, and its unit [SI per unit]."""

    field: str
    read: Callable[[Table, str], Any]
    scale: float = 1.0


def _number(t: Table, name: str) -> float | None:
    return t.number(name)


def _integer(t: Table, name: str) -> int | None:
    return t.integer(name, lo=0)


def _string(t: Table, name: str) -> str | None:
    return t.string(name)


def _boolean(t: Table, name: str) -> bool | None:
    return t.boolean(name, default=False)


def _pair(t: Table, name: str) -> tuple[float, ...] | None:
    return t.numbers(name, 2, positive=True)


def _triple(t: Table, name: str) -> tuple[float, ...] | None:
    return t.numbers(name, 3)


MM, DEG = 1e-3, math.radians(1.0)
SIM_KEYS = {
    "timestep_s": _Key("timestep", _number),
    "foot_friction": _Key("foot_friction", _number),
    "foot_condim": _Key("foot_condim", _integer),
    "cone": _Key("cone", _string),
    "impratio": _Key("impratio", _number),
    "noslip_iterations": _Key("noslip_iterations", _integer),
    "servo_compliance_deg": _Key("compliance", _number, DEG),
    "servo_kp_nm_rad": _Key("kp", _number),
    "servo_kv_nm_s_rad": _Key("kv", _number),
    "servo_torque_nm": _Key("force_limit", _number),
    "backlash_deg": _Key("backlash", _number, DEG),
    "payload_kg": _Key("payload", _number),
    "payload_pos_mm": _Key("payload_pos", _triple, MM),
    "armature_kg_m2": _Key("armature", _number),
    "back_emf": _Key("back_emf", _boolean),
    "imu_pos_mm": _Key("imu_pos", _triple, MM),
    "settle_s": _Key("settle_time", _number),
    "self_collision": _Key("self_collision", _boolean),
}
"""``[sim]`` keys of the physics (:class:`~hexsim.world.config.SimConfig`)."""
SENSOR_KEYS = {
    "joint_rate_hz": _Key("joint_rate", _number),
    "joint_resolution_deg": _Key("joint_resolution", _number, DEG),
    "joint_noise_deg": _Key("joint_noise", _number, DEG),
    "imu_rate_hz": _Key("imu_rate", _number),
    "imu_noise_deg": _Key("imu_noise", _number, DEG),
    "gyro_noise_rad_s": _Key("gyro_noise", _number),
    "imu_latency_s": _Key("imu_latency", _number),
}
"""``[sim]`` keys of the sensor streams (:class:`~hexsim.world.sensors.SensorConfig`)."""
TIMING_KEYS = {name: _Key(name, _number) for name in (
    "stand_s", "window_s", "tail_s", "max_recovery_s", "topple_deg", "plain_walk_s")}
TIMING_KEYS["paper_tables"] = _Key("paper_tables", _boolean)
"""``[experiment]`` keys of the clock (:class:`~hexsim.experiment.scenario.Timing`)."""
US = 1e-6
COMPUTE_KEYS = {
    "compute_model": _Key("kind", _string), "compute_scale": _Key("scale", _number),
    "joint_call_us": _Key("joint_call", _number, US), "imu_call_us": _Key("imu_call", _number, US),
    "attempt_us": _Key("attempt", _number, US), "state_us": _Key("per_state", _number, US),
}
"""``[experiment]`` keys of the compute-time model
(:class:`~hexsim.control.controller.ComputeModel`)."""
BASELINE_KEYS = {
    "kp": _Key("kp", _number), "ki_per_s": _Key("ki", _number), "kd_s": _Key("kd", _number),
    "limit_deg": _Key("limit", _number, DEG), "d_filter_s": _Key("d_filter_s", _number),
}
"""``[baseline]`` keys: the IMU levelling PID (:class:`~hexsim.control.pid.PidConfig`)."""
SCENARIO_KEYS = {
    "kind": _Key("kind", _string), "friction": _Key("friction", _number),
    "size_mm": _Key("size", _pair, MM), "outward_mm": _Key("outward", _number, MM),
    "thickness_mm": _Key("thickness", _number, MM), "depth_mm": _Key("depth", _number, MM),
    "impulse_n_s": _Key("impulse", _number), "push_s": _Key("push_s", _number),
    "slope_deg": _Key("slope", _number, DEG), "touchdown": _Key("touchdown", _integer),
}
"""``[scenario.NAME]`` keys (:class:`~hexsim.experiment.scenario.Scenario`)."""
SCHEMA: dict[str, tuple[str, ...]] = {
    "sim": (*SIM_KEYS, *SENSOR_KEYS), "experiment": (*TIMING_KEYS, *COMPUTE_KEYS),
    "baseline": tuple(BASELINE_KEYS), "scenario.*": tuple(SCENARIO_KEYS)}
"""The world's tables and keys (hexrun's :data:`~hexrun.config.WORLD_TABLES`); unknown keys
are checked against it, as hexrun checks its own (docs/config.md)."""


def _scaled(value: Any, scale: float) -> Any:
    if scale == 1.0 or value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, tuple):
        return tuple(v * scale for v in value)
    return value * scale


@dataclass(frozen=True)
class World:
    """Everything the robot's TOML says about its simulated world and experiment.

    Attributes:
        sim: physics. sensors: sensor streams. timing: the experiment's clock.
        baseline: the IMU levelling PID's gains.
        scenarios: name -> scenario, the library's (every kind, derived sizes) with the
            config's ``[scenario.NAME]`` tables over them, in the library's order first.
    """

    sim: SimConfig
    sensors: SensorConfig
    timing: Timing
    baseline: PidConfig
    scenarios: dict[str, Scenario]

    def scenario(self, name: str) -> Scenario:
        """The scenario called ``name``.

        Raises:
            ConfigError: there is none (the message lists them).
        """
        if name not in self.scenarios:
            raise ConfigError("experiment.scenario", name,
                              f"one of {', '.join(self.scenarios)}")
        return self.scenarios[name]


def _read(table: Table, keys: dict[str, _Key]) -> dict[str, Any]:
    """The fields a table sets (its bad values are recorded in its problems)."""
    out: dict[str, Any] = {}
    for name, key in keys.items():
        if name in table.data:
            value = key.read(table, name)
            if value is not None:
                out[key.field] = _scaled(value, key.scale)
    return out


def _make(problems: Problems, build: Callable[[], T]) -> T | None:
    """``build()``, its ConfigError recorded (None then)."""
    try:
        return build()
    except ConfigError as exc:
        problems.add(exc)
        return None


def world_from_config(config: HexstabConfig) -> World:
    """The world of ``config`` (its ``[sim]``, ``[experiment]``, ``[baseline]`` and
    ``[scenario.NAME]`` tables over the defaults).

    Raises:
        ConfigError: the one problem found, or
            :class:`~hexrun.errors.ConfigProblemsError` listing every problem (bad values,
            unknown keys with the closest known one).
    """
    raw = config.world
    problems = Problems(config.source)
    problems.items += unknown_keys(raw, SCHEMA)

    def table(name: str) -> Table:
        return Table(raw.get(name, {}), name, problems)

    sim_t = table("sim")
    sim = _make(problems, lambda: SimConfig(**_read(sim_t, SIM_KEYS)))
    sensors = _make(problems, lambda: SensorConfig(**_read(sim_t, SENSOR_KEYS)))
    timing_t, baseline_t = table("experiment"), table("baseline")
    compute = _make(problems, lambda: ComputeModel(**_read(timing_t, COMPUTE_KEYS)))
    timing = _make(problems, lambda: Timing(**_read(timing_t, TIMING_KEYS),
                                            compute=compute or ComputeModel()))
    baseline = _make(problems, lambda: PidConfig(**_read(baseline_t, BASELINE_KEYS)))
    scenarios = {s.name: s for s in DEFAULT_SCENARIOS}
    for name, data in table("scenario").data.items():
        t = Table(data, f"scenario.{name}", problems)
        fields = _read(t, SCENARIO_KEYS)
        kind = fields.setdefault("kind", scenarios[name].kind if name in scenarios else name)
        if kind not in KINDS:
            problems.add(ConfigError(f"scenario.{name}.kind", kind,
                                     f"one of {', '.join(KINDS)} (a scenario whose name is "
                                     "not a kind needs a 'kind' key)"))
            continue
        base = scenarios.get(name, Scenario(name=name, kind=kind))
        made = _make(problems, lambda base=base, fields=fields: replace(base, **fields))
        if made is not None:
            scenarios[name] = made
    problems.raise_if_any()
    return World(sim, sensors, timing, baseline, scenarios)  # type: ignore[arg-type]
