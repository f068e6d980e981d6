"""Every name in a hexstab-cache HDF5 file, and the schema version.

Shared by the writer (hexcache) and the reader (hexrun) so the two cannot drift apart.
The normative description is ``docs/artefact-format.md``.

Layout (schema 1.x)::

    /                       attrs: format, schema_version, creator, created_utc,
                                   config_json, build_json, nq, n_legs, n_points, n_trees
      robot/                attrs: base_link, legs_json, foot_frames_json, joint_names_json
        urdf                utf-8 bytes (uint8), attr sha256
      cycle/                attrs: period (NaN when unknown)
        phase (n,)  time (n,)  q (n, nq)
      seeds/
        cycle_index (n_trees,) int64   phase (n_trees,) float64
      forest/               attrs: check_step (since 1.3)
        points (N, nq) float64   tree (N,) int32   parent (N,) int64   depth (N,) int32
      constraints/          attrs: mode, roll_limit, pitch_limit, contact_tol, min_margin
        centres_in_local (L, 3)   outer_half (3,)   inner_half (3,)
      index/                attrs: kind, leaf_size (+ what hexrun.index documents)
        ...                 plain arrays defined by hexrun.index

Every dataset carries an attribute ``sha256``: the hex SHA-256 of its data as C-ordered
little-endian bytes of the stored dtype. Every dataset is written with HDF5's fletcher32
filter as well.
"""

from __future__ import annotations

FORMAT = "hexstab-cache"
SCHEMA_MAJOR = 1
SCHEMA_MINOR = 3  # 1.1: /index/leaf_center; 1.2: every facet; 1.3: v110, /forest check_step
SCHEMA_VERSION = f"{SCHEMA_MAJOR}.{SCHEMA_MINOR}"
LIBVER = ("v110", "v110")
"""HDF5 file format of files since 1.3: superblock 3, checksummed object headers."""
V110_SINCE = (1, 3)
MIN_SUPERBLOCK_V110 = 2
"""Superblock versions from 2 on checksum the file's metadata (HDF5 1.8+ formats)."""
EVERY_FACET_SINCE = (1, 2)
"""First schema whose points are in M_stable on every resting facet (before: on the least
tilted one; :class:`hexrun.model.support.SupportPredictor`)."""

# root attributes
A_FORMAT = "format"
A_SCHEMA = "schema_version"
A_CREATOR = "creator"
A_CREATED = "created_utc"
A_CONFIG = "config_json"
A_BUILD = "build_json"
A_NQ = "nq"
A_NLEGS = "n_legs"
A_NPOINTS = "n_points"
A_NTREES = "n_trees"
A_SHA256 = "sha256"  # on every dataset

# robot
G_ROBOT = "robot"
D_URDF = "robot/urdf"
A_BASE_LINK = "base_link"
A_LEGS = "legs_json"
A_FOOT_FRAMES = "foot_frames_json"
A_JOINT_NAMES = "joint_names_json"

# cycle
G_CYCLE = "cycle"
D_CYCLE_PHASE = "cycle/phase"
D_CYCLE_TIME = "cycle/time"
D_CYCLE_Q = "cycle/q"
A_PERIOD = "period"

# seeds
D_SEED_INDEX = "seeds/cycle_index"
D_SEED_PHASE = "seeds/phase"

# forest
G_FOREST = "forest"
A_CHECK_STEP = "check_step"  # since 1.3: edge-check step of the recovery [rad]
CHECK_STEP_SINCE = (1, 3)
MAX_CHECK_STEP = 0.05
"""[rad] the largest edge-check step a reader accepts: a coarser check would let a foot tip
move tens of millimetres between checked states."""
D_POINTS = "forest/points"
D_TREE = "forest/tree"
D_PARENT = "forest/parent"
D_DEPTH = "forest/depth"

# constraints
G_CONSTRAINTS = "constraints"
D_CENTRES = "constraints/centres_in_local"
D_OUTER = "constraints/outer_half"
D_INNER = "constraints/inner_half"
A_MODE = "mode"
A_ROLL = "roll_limit"
A_PITCH = "pitch_limit"
A_CONTACT_TOL = "contact_tol"
A_MIN_MARGIN = "min_margin"

# index
G_INDEX = "index"
A_INDEX_KIND = "kind"

REBUILD_HINT = "rebuild it with: hexcache build CONFIG --out FILE"


def parse_version(version: str) -> tuple[int, int]:
    """(major, minor) of a checked "major.minor" string."""
    major, minor = version.split(".")
    return int(major), int(minor)


def every_facet_rule(version: tuple[int, int]) -> bool:
    """Whether a file of schema ``(major, minor)`` was grown under the every-facet rule."""
    return version >= EVERY_FACET_SINCE


def legacy_facet_note(version: str) -> str:
    """What a reader says about a file grown under the least-tilted-facet rule."""
    since = ".".join(map(str, EVERY_FACET_SINCE))
    return (f"schema {version}: its points were grown in M_stable on the least tilted resting "
            f"facet only (before schema {since}); it is checked under that rule, and the "
            f"stabiliser uses only the points that meet the constraints on every resting facet; "
            f"{REBUILD_HINT}")

# --------------------------------------------------------------------------- layout table
# Groups every schema-1.x file has (the index group's arrays are defined by hexrun.index).
GROUPS = (G_ROBOT, G_CYCLE, "seeds", G_FOREST, G_CONSTRAINTS, G_INDEX)

# Required datasets: stored dtype (little-endian) and symbolic shape. Symbols are the root
# count attributes (nq, n_legs, n_points, n_trees) or free sizes bound by the first dataset
# that uses them (n_urdf_bytes, n_cycle). Readers compare dtype kind and item size, so a
# big-endian copy of the same type is accepted.
DATASETS: dict[str, tuple[str, tuple[str | int, ...]]] = {
    D_URDF: ("u1", ("n_urdf_bytes",)),
    D_CYCLE_PHASE: ("<f8", ("n_cycle",)),
    D_CYCLE_TIME: ("<f8", ("n_cycle",)),
    D_CYCLE_Q: ("<f8", ("n_cycle", A_NQ)),
    D_SEED_INDEX: ("<i8", (A_NTREES,)),
    D_SEED_PHASE: ("<f8", (A_NTREES,)),
    D_POINTS: ("<f8", (A_NPOINTS, A_NQ)),
    D_TREE: ("<i4", (A_NPOINTS,)),
    D_PARENT: ("<i8", (A_NPOINTS,)),
    D_DEPTH: ("<i4", (A_NPOINTS,)),
    D_CENTRES: ("<f8", (A_NLEGS, 3)),
    D_OUTER: ("<f8", (3,)),
    D_INNER: ("<f8", (3,)),
}

# Required attributes: object path -> {name: "str" | "int" | "float"}.
ATTRIBUTES: dict[str, dict[str, str]] = {
    "/": {A_FORMAT: "str", A_SCHEMA: "str", A_CREATOR: "str", A_CREATED: "str",
          A_CONFIG: "str", A_BUILD: "str", A_NQ: "int", A_NLEGS: "int", A_NPOINTS: "int",
          A_NTREES: "int"},
    G_ROBOT: {A_BASE_LINK: "str", A_LEGS: "str", A_FOOT_FRAMES: "str", A_JOINT_NAMES: "str"},
    G_CYCLE: {A_PERIOD: "float"},
    G_CONSTRAINTS: {A_MODE: "str", A_ROLL: "float", A_PITCH: "float", A_CONTACT_TOL: "float",
                    A_MIN_MARGIN: "float"},
    G_INDEX: {A_INDEX_KIND: "str"},
}
ATTRIBUTES_SINCE: dict[tuple[int, int], dict[str, dict[str, str]]] = {
    CHECK_STEP_SINCE: {G_FOREST: {A_CHECK_STEP: "float"}},
}
"""Attributes required from a minor version on (older files do not have them)."""

# Sizes a reader refuses before allocating anything.
MAX_ELEMENTS = 10**9
"""Most elements any one dataset may declare."""
MAX_NQ = 10_000
"""Most joints a robot may declare."""
