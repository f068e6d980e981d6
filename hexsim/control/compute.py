"""The robot computer's time: what each stabiliser call costs, and the board's planning clock.

:class:`ComputeModel` (``[experiment]``) says how long the modelled board takes for a call:
under ``work`` a cost by the call's kind (a joint sample, an IMU sample), and for a call that
plans, a planning attempt's fixed cost and a cost per state the validity rule checked, each
call's cost times a factor drawn from the measured spread (``call_spread``,
``attempt_spread``: the committed ``bench/results/compute_cost.json`` of the kernel path
``compute_path``), all times ``compute_scale``; under ``measured`` the call's wall time.
:class:`BoardTime` draws the factors (seeded per episode: the same bits whatever the load)
and is the clock hexrun's recovery reads (:mod:`hexrun.recovery.clock`): it advances by the
modelled cost of every state checked, so that the planning cap ``plan_budget_s`` fires where
it would on the modelled board. docs/experiments.md §2.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from hexrun.config.param import NUMBERS, STRING, check_params, param, params_of
from hexrun.errors import ConfigError
from hexsim.units import US

COMPUTE_MODELS = ("work", "measured")
COMPUTE_PATHS = ("compiled", "numpy")
"""The kernel paths a cost can be measured on (the runtime key ``kernels``)."""
SPREAD_LEVELS = (0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 0.99, 0.995, 0.999, 0.9999, 1.0)
"""The quantile levels of the spreads (``joint_spread``, ``imu_spread``, ``attempt_spread``):
dense in the tail, so that a rare slow call (the largest one measured) is drawn about as
rarely as it was measured, not smeared over the last percent."""
CALL_KINDS = ("joint", "imu")
"""The calls by sample: ``on_joints``, and ``on_imu`` (``on_path_done`` costs as one)."""
_LEVELS = "at the quantiles 0, 10, 25, 50, 75, 90, 95, 99, 99.5, 99.9, 99.99 and 100 %"
_STREAM = 0xC0375  # the draws' stream, apart from the episode's other generators


def _spread(key: str, what: str, default: tuple[float, ...]) -> tuple[float, ...]:
    return param(key, f"{what}: its measured cost over the model's, {_LEVELS} "
                 "(non-decreasing; one factor drawn per call)", kind=NUMBERS,
                 n=len(SPREAD_LEVELS), lo=0, lo_open=True, default=default)


@dataclass(frozen=True)
class ComputeModel:
    """How long the robot's computer takes for each stabiliser call (``[experiment]``). The
    defaults are the committed ``bench/results/compute_cost.json`` (``compute_path``'s)."""

    kind: str = param("compute_model", "`work` (the costs below, drawn, seeded) or "
                      "`measured` (the call's wall time)", kind=STRING,
                      choices=COMPUTE_MODELS, default="work")
    scale: float = param("compute_scale", "every cost times this (1: this workstation; a "
                         "robot computer's factor)", lo=0, default=1.0)
    path: str = param("compute_path", "the kernel path (runtime `kernels`) the costs below "
                      "were measured on (`bench/compute_cost.py`)", kind=STRING,
                      choices=COMPUTE_PATHS, default="compiled")
    joint_call: float = param("joint_call_us", "a joint call without planning (median)", US,
                              lo=0, default=295.2e-6)
    imu_call: float = param("imu_call_us", "an IMU call without planning (median)", US,
                            lo=0, default=62.41e-6)
    attempt: float = param("attempt_us", "a planning attempt's fixed cost (median)", US,
                           lo=0, default=1972.0e-6)
    per_state: float = param("state_us", "planning time per state the validity rule checked "
                             "(median; what the planning cap counts)", US, lo=0,
                             default=1.859e-6)
    joint_spread: tuple[float, ...] = _spread(
        "joint_spread", "a joint call without planning",
        (0.1576, 0.2359, 0.853, 1.0, 1.196, 1.388, 1.513, 1.83, 1.967, 2.268, 2.581, 41.71))
    imu_spread: tuple[float, ...] = _spread(
        "imu_spread", "an IMU call without planning",
        (0.09167, 0.218, 0.9201, 1.0, 1.236, 1.661, 4.223, 4.981, 5.456, 7.338, 38.6, 1250.0))
    attempt_spread: tuple[float, ...] = _spread(
        "attempt_spread", "a call that plans",
        (0.6423, 0.9168, 0.9518, 1.0, 1.042, 1.083, 1.133, 1.473, 1.526, 1.568, 1.578, 1.579))

    def __post_init__(self) -> None:
        check_params("experiment", self, COMPUTE_PARAMS)
        for name in SPREADS:
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != len(SPREAD_LEVELS) or not all(np.isfinite(v)) or min(v) <= 0 \
                    or any(b < a for a, b in pairwise(v)):
                raise ConfigError(f"experiment.{name}", list(v),
                                  f"{len(SPREAD_LEVELS)} non-decreasing numbers > 0")


SPREADS = ("joint_spread", "imu_spread", "attempt_spread")
COMPUTE_PARAMS = params_of(ComputeModel)
"""The ``[experiment]`` keys of the compute-time model."""


class BoardTime:
    """The modelled board's time in one episode, and its clock for hexrun's recovery.

    Before each call, :meth:`begin` draws the call's factor (one uniform number per call,
    from a generator seeded by ``seed``: the same draws whatever the load); during it,
    hexrun's planner reads the clock (``__call__``) and charges every validity call
    (:meth:`charge`), which advances the clock by ``factor * scale * state_us`` per state;
    :meth:`cost` is then the whole call's modelled time.

    Args:
        model: the compute model (kind ``work``). seed: the episode's seed.

    Attributes:
        now: the clock [s]: the modelled planning time of the episode so far.
    """

    def __init__(self, model: ComputeModel, seed: int) -> None:
        self.model = model
        self._rng = np.random.default_rng(np.random.SeedSequence([_STREAM, int(seed)]))
        self.now = 0.0
        self._u = 0.5
        self._rate = 0.0  # [s] per state checked during this call

    def __call__(self) -> float:
        return self.now

    def charge(self, states: int) -> None:
        """The validity rule has checked ``states`` states: the board spent their time."""
        self.now += self._rate * states

    def _factor(self, spread: tuple[float, ...]) -> float:
        return float(np.interp(self._u, SPREAD_LEVELS, spread))

    def begin(self) -> None:
        """A call starts: draw its factor."""
        m = self.model
        self._u = float(self._rng.random())
        self._rate = self._factor(m.attempt_spread) * m.scale * m.per_state

    def cost(self, kind: str, states: int | None) -> float:
        """The modelled time [s] of the call just made: of ``kind`` (:data:`CALL_KINDS`),
        that planned once with ``states`` states checked (None: it did not plan)."""
        m = self.model
        base = m.joint_call if kind == "joint" else m.imu_call
        if states is None:
            return self._factor(m.joint_spread if kind == "joint" else m.imu_spread) \
                * m.scale * base
        return self._factor(m.attempt_spread) * m.scale * (base + m.attempt
                                                           + m.per_state * states)
