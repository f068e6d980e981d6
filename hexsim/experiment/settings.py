"""The simulated world and the experiment from the robot's TOML: ``[sim]``, ``[experiment]``,
``[baseline]`` and ``[scenario.NAME]``.

hexrun keeps these tables as read (``HexstabConfig.world``); this module validates them like
every other key, with hexrun's one reader of declared keys (units in the key names, bounds in
the key's unit, every problem found before any is reported, unknown keys named with the
closest known one) and turns them into the simulator's settings. Every key is optional: an
unset value is a generic default, and a scenario's unset sizes are derived from the robot
(:mod:`hexsim.experiment.scenario.placement`). The keys are declared with the settings they set
(:class:`~hexsim.world.config.SimConfig`, :class:`~hexsim.world.sensors.SensorConfig`,
:class:`~hexsim.control.controller.ComputeModel`, :class:`~hexsim.control.pid.PidConfig`)
or here (the experiment's :class:`~hexsim.experiment.scenario.Timing` and
:class:`~hexsim.experiment.scenario.Scenario`), and listed in docs/config.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import NamedTuple, TypeVar

from hexrun.config import HexstabConfig
from hexrun.config.param import (
    BOOLEAN,
    INTEGER,
    NUMBERS,
    STRING,
    Param,
    declared,
    keys_of,
    params_for,
    read_params,
    si_unit,
)
from hexrun.config.table import Problems, Table, unknown_keys
from hexrun.errors import ConfigError
from hexsim.control.controller import COMPUTE_PARAMS, ComputeModel
from hexsim.control.pid import PID_PARAMS, PidConfig
from hexsim.experiment.scenario import DEFAULT_SCENARIOS, KINDS, Scenario, Timing
from hexsim.units import DEG, MM, S
from hexsim.world.config import SIM_PARAMS, SimConfig
from hexsim.world.sensors import SENSOR_PARAMS, SensorConfig

T = TypeVar("T")

TIMING_PARAMS = params_for(
    Timing,
    declared("stand_s", "standing time before walking, with the controller already running on "
             "the sensor streams", S, field="stand_s", lo=0.1),
    declared("window_s", "length of the metrics window, which starts at the scenario's onset",
             S, field="window_s", lo=0, lo_open=True),
    declared("tail_s", "simulated time after the metrics window", S, field="tail_s", lo=0),
    declared("max_recovery_s", "longest wait for a recovery to finish after the window", S,
             field="max_recovery_s", lo=0),
    declared("topple_deg", "|roll| or |pitch| beyond this counts as a topple",
             si_unit("deg"), field="topple_deg", lo=0, lo_open=True, hi=90, hi_open=True),
    declared("plain_walk_s", "duration of the plain-floor walks that count false detections",
             S, field="plain_walk_s", lo=0, lo_open=True),
    declared("paper_tables", "this is the paper's robot: show the paper's numbers beside ours",
             kind=BOOLEAN, field="paper_tables"))
"""``[experiment]`` keys of the clock (:class:`~hexsim.experiment.scenario.Timing`)."""

_DERIVED = "derived from the robot"
SCENARIO_PARAMS = params_for(
    Scenario,
    declared("kind", "the event ([world.md](world.md) §4)", kind=STRING, choices=KINDS,
             field="kind", default_text="NAME"),
    declared("friction", "sliding friction of the plate or patches (plate, ice, slope)",
             field="friction", lo=0, lo_open=True, hi=2),
    declared("size_mm", "edges of a plate, patch or hole: x along the walk, y across", MM,
             kind=NUMBERS, n=2, lo=0, lo_open=True, hi=2000, field="size",
             unit_text="mm, 2 values", default_text=_DERIVED),
    declared("outward_mm", "how far a plate's or patch's centre lies outward of the "
             "foothold, away from the robot", MM, field="outward", lo=-1000, hi=1000,
             default_text=_DERIVED),
    declared("thickness_mm", "plate or patch thickness", MM, field="thickness", lo=0,
             lo_open=True, hi=20),
    declared("depth_mm", "how much lower the ground is in a hole", MM, field="depth", lo=1,
             hi=500, default_text=_DERIVED),
    declared("impulse_n_s", "the push's impulse", si_unit("N s"), field="impulse", lo=0,
             hi=1000, default_text=_DERIVED),
    declared("push_s", "how long the push lasts", S, field="push_s", lo=0, lo_open=True,
             hi=2),
    declared("slope_deg", "the incline walked across (kind slope; its left side uphill)",
             DEG, field="slope", lo=-30, hi=30),
    declared("touchdown", "which landing of the leg the event is placed at (0: its first)",
             kind=INTEGER, unit_text="count", field="touchdown", lo=0))
"""``[scenario.NAME]`` keys (:class:`~hexsim.experiment.scenario.Scenario`)."""


class WorldTable(NamedTuple):
    """A part of a world table: its name (``"scenario.*"``: [scenario.NAME]), what it sets
    and its keys."""

    table: str
    title: str
    params: tuple[Param, ...]


WORLD_TABLES = (
    WorldTable("sim", "the physics", SIM_PARAMS),
    WorldTable("sim", "the sensors", SENSOR_PARAMS),
    WorldTable("experiment", "the clock", TIMING_PARAMS),
    WorldTable("experiment", "the robot computer", COMPUTE_PARAMS),
    WorldTable("baseline", "the levelling PID", PID_PARAMS),
    WorldTable("scenario.*", "an event", SCENARIO_PARAMS),
)
"""The world's tables, each part with its keys (docs/config.md's tables)."""
SCHEMA: dict[str, tuple[str, ...]] = {}
for _part in WORLD_TABLES:
    SCHEMA[_part.table] = SCHEMA.get(_part.table, ()) + keys_of(_part.params)
"""The world's tables and keys (hexrun's :data:`~hexrun.config.WORLD_TABLES`); unknown keys
are checked against it, as hexrun checks its own (docs/config.md)."""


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

    def read(t: Table, params: tuple[Param, ...]) -> dict:
        return read_params(t, params, defaults=False)

    sim_t, timing_t, baseline_t = table("sim"), table("experiment"), table("baseline")
    sim = _make(problems, lambda: SimConfig(**read(sim_t, SIM_PARAMS)))
    sensors = _make(problems, lambda: SensorConfig(**read(sim_t, SENSOR_PARAMS)))
    compute = _make(problems, lambda: ComputeModel(**read(timing_t, COMPUTE_PARAMS)))
    timing = _make(problems, lambda: Timing(**read(timing_t, TIMING_PARAMS),
                                            compute=compute or ComputeModel()))
    baseline = _make(problems, lambda: PidConfig(**read(baseline_t, PID_PARAMS)))
    scenarios = {s.name: s for s in DEFAULT_SCENARIOS}
    for name, data in table("scenario").data.items():
        t = Table(data, f"scenario.{name}", problems)
        fields = read(t, SCENARIO_PARAMS)
        if t.failed:
            continue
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
    if sim is None or sensors is None or timing is None or baseline is None:
        raise ConfigError("sim", raw, "valid world tables")  # unreachable: raised above
    return World(sim, sensors, timing, baseline, scenarios)
