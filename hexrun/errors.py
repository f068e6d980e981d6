"""The one exception hierarchy of hexstab.

Every failure the project reports is a :class:`HexstabError`. Callers that must never
crash (a robot's control loop, a CLI) catch that one class. Subclasses carry the data
that explains the failure as attributes, and messages name what was allowed.
"""

from __future__ import annotations


class HexstabError(Exception):
    """Root of every error raised by hexrun, hexcache and hexsim."""


class ConfigError(HexstabError):
    """A configuration file or value is missing, mistyped or impossible.

    Attributes:
        key: dotted key of the offending entry, e.g. ``"constraints.inner_size_mm"``.
        value: the value found (``None`` when missing).
        allowed: a short description of what would be accepted.
    """

    def __init__(self, key: str, value: object, allowed: str) -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        shown = "missing" if value is None else repr(value)
        super().__init__(f"config key '{key}': {shown}; expected {allowed}")


class ModelError(HexstabError):
    """The robot description (URDF) cannot be turned into a hexapod model."""


class KinematicsError(HexstabError):
    """Inverse kinematics has no admissible solution."""


class OutOfReachError(KinematicsError):
    """An IK target is out of the leg's reach.

    Attributes:
        leg: leg name.
        target: the target tip position in the body frame [m].
        residual: distance of the best solution found from the target [m].
    """

    def __init__(self, leg: str, target: object, residual: float) -> None:
        self.leg = leg
        self.target = target
        self.residual = residual
        super().__init__(
            f"leg '{leg}': target {target} [m, body frame] is out of reach "
            f"(best solution found is {residual * 1000:.2f} mm away)"
        )


class JointLimitError(KinematicsError):
    """An IK solution exists but violates a joint limit.

    Attributes:
        joint: joint name.
        value: the joint angle needed [rad].
        lower: lower limit [rad].
        upper: upper limit [rad].
    """

    def __init__(self, joint: str, value: float, lower: float, upper: float) -> None:
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"joint '{joint}': IK needs {value:.4f} rad, outside its limits "
            f"[{lower:.4f}, {upper:.4f}] rad"
        )


class CycleError(HexstabError):
    """A gait cycle (generated or read from a file) is unusable."""
