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
        unknown: the key itself is not one the config knows (a typo, most often).
    """

    def __init__(self, key: str, value: object, allowed: str, *, unknown: bool = False) -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        self.unknown = unknown
        shown = "missing" if value is None else repr(value)
        if key.startswith("--"):  # a command-line option, named as such
            super().__init__(f"{key}: {shown}; expected {allowed}")
        elif unknown:
            super().__init__(f"config key '{key}' ({shown}) is unknown; expected {allowed}")
        else:
            super().__init__(f"config key '{key}': {shown}; expected {allowed}")


class ConfigProblemsError(ConfigError):
    """Several problems in one config, all reported at once (one line each).

    Attributes:
        problems: the individual errors; ``key``, ``value`` and ``allowed`` are the first's.
    """

    def __init__(self, problems: list[ConfigError], source: str = "") -> None:
        first = problems[0]
        self.key, self.value, self.allowed, self.unknown = (first.key, first.value,
                                                            first.allowed, first.unknown)
        self.problems = list(problems)
        where = f" in {source}" if source else ""
        HexstabError.__init__(self, "\n".join([f"{len(problems)} problems{where}:",
                                               *(f"  {p}" for p in problems)]))


class ConfigFileError(ConfigError):
    """The config file cannot be read or is not valid TOML (``key`` is ``"<file>"``)."""

    def __init__(self, path: str, reason: str) -> None:
        self.key, self.value, self.allowed, self.unknown = "<file>", path, reason, False
        HexstabError.__init__(self, f"cannot read config file {path}: {reason}")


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


class ArtefactError(HexstabError):
    """A cache artefact cannot be used. ``hdf5_path`` names the object at fault ("/" for the
    file itself) and ``file`` the file on disk; both also appear in the message."""

    def __init__(self, message: str, *, file: str = "", hdf5_path: str = "/") -> None:
        self.file = file
        self.hdf5_path = hdf5_path
        where = (f"{file}:{hdf5_path}" if hdf5_path != "/" else file) if file else hdf5_path
        super().__init__(f"{where}: {message}")


class NotAnArtefactError(ArtefactError):
    """Not an HDF5 file, truncated, or not a hexstab-cache (wrong format name)."""


class SchemaVersionError(ArtefactError):
    """The file's schema major version is not the one this hexrun reads."""


class ArtefactStructureError(ArtefactError):
    """A required group, dataset or attribute is missing, or has the wrong dtype or shape,
    or declares an absurd size."""


class ArtefactIntegrityError(ArtefactError):
    """Stored data does not match its checksum (fletcher32 or the stored sha256)."""


class ArtefactValueError(ArtefactError):
    """Stored values are invalid: NaN or inf, out of range, inconsistent with each other."""


class ModelMismatchError(ArtefactError):
    """The stored points are not in M_stable under the stored robot model and constraints."""


class IndexCorruptError(ArtefactError):
    """The stored KD-tree index is inconsistent with the points."""


class UnsafeArtefactError(ArtefactError):
    """The file uses HDF5 features that reach outside it (external links, virtual datasets)."""


class ArtefactWriteError(ArtefactError):
    """A cache artefact cannot be written: invalid inputs, an unwritable folder, a full disk.
    Any file already at the destination is left untouched."""


class SimulationError(HexstabError):
    """The simulator (hexsim's MuJoCo model) cannot be built, is used wrongly, or diverged."""


class RecoveryError(HexstabError):
    """A recovery problem or path is malformed (shapes, non-finite values, bad limits)."""


class MessageError(HexstabError):
    """A ROS message cannot be turned into hexrun's inputs (joint names, positions, an IMU
    without orientation), or a decision cannot be turned into a message."""


class BagError(HexstabError):
    """A bag file cannot be used: missing, not a bag, truncated, missing topics, wrong
    message types or stamps that go backwards. The message names the file and the topic."""
class ConstraintMismatchError(HexstabError):
    """The artefact was built for other constraints than the runtime's (mode, cuboids,
    limits, contact tolerance, stability margin, facet rule).

    Attributes:
        differences: one phrase per difference, naming the artefact's and the runtime's value.
        file: the artefact.
    """

    def __init__(self, differences: list[str], file: str) -> None:
        self.differences = list(differences)
        self.file = file
        super().__init__(
            f"{file}: the artefact was built for other constraints than the runtime's: "
            + "; ".join(self.differences) + " (rebuild it with: hexcache build CONFIG --out "
            "FILE, or set [runtime] on_constraint_mismatch = \"use_artefact\" to run with the "
            "artefact's constraints and only its points inside the runtime's M_stable)")
