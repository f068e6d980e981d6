"""Regenerate the golden artefact of the current schema version: ``golden_v<major>.<minor>.h5``.

A small but real cache: the default config, a 64-sample tripod cycle, four trees of 20 nodes
grown with OMPL, a KD-tree with leaves of at most 8 points. The output is deterministic
apart from the ``created_utc`` attribute (paths in the stored config are made relative to
the repository so the file does not depend on where it is checked out).

Usage (from the repository root)::

    python tests/data/make_golden.py            # writes tests/data/golden_v<current>.h5

A released schema version's golden file is never regenerated: add the new version's file
next to it (tests/test_artefact.py loads every ``golden_v*.h5``).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hexcache import __version__
from hexcache.build.writer import write_artefact
from hexcache.forest import ForestParams, cycle_box, grow_forest
from hexgait import TripodGait
from hexrun.artefact import schema
from hexrun.config import load_config
from hexrun.index import KDIndex
from hexrun.model.robot import build_robot

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "configs" / "phantomx_tripod.toml"
OUT = Path(__file__).resolve().parent / f"golden_v{schema.SCHEMA_VERSION}.h5"

CYCLE_SAMPLES = 64
SEEDS = (0, 16, 32, 48)
NODES_PER_TREE = 20
FOREST_SEED = 1
STEP = 0.05  # [rad]
CHECK_STEP = 0.0032  # [rad]
BOUNDS_MARGIN = 0.35  # [rad]
LEAF_SIZE = 8


def small_artefact_inputs() -> dict[str, Any]:
    """The keyword arguments of :func:`hexcache.build.writer.write_artefact` for the small cache
    (all but ``path``). Takes about a second."""
    config = load_config(CONFIG)
    robot = build_robot(config)
    cycle = TripodGait(robot, config.gait).cycle(CYCLE_SAMPLES)
    lo, hi = cycle_box(cycle.q, BOUNDS_MARGIN, robot.model.lower, robot.model.upper)
    seed_index = np.array(SEEDS, dtype=np.int64)
    params = ForestParams(nodes_per_tree=NODES_PER_TREE, seed=FOREST_SEED, step=STEP,
                          check_step=CHECK_STEP, lower=lo, upper=hi)
    forest = grow_forest(robot.cmap, cycle.q[seed_index], params, jobs=1)
    index = KDIndex.build(forest.points, leaf_size=LEAF_SIZE)
    relative = dataclasses.replace(
        config, source=str(CONFIG.relative_to(REPO)),
        robot=dataclasses.replace(config.robot,
                                  urdf_path=str(Path(config.robot.urdf_path).relative_to(REPO))))
    build_info = {
        "cycle_samples": CYCLE_SAMPLES,
        "seeds": list(SEEDS),
        "forest": {"nodes_per_tree": NODES_PER_TREE, "seed": FOREST_SEED, "step_rad": STEP,
                   "check_step_rad": CHECK_STEP, "bounds_margin_rad": BOUNDS_MARGIN,
                   "lower_rad": lo.tolist(), "upper_rad": hi.tolist()},
        # motions and states checked per tree (deterministic; the timings are not stored)
        "tree_checks": forest.stats[:, :2].astype(int).tolist(),
        "index": {"leaf_size": LEAF_SIZE},
    }
    return {"config": relative, "robot": robot, "cycle": cycle, "seed_index": seed_index,
            "forest": forest, "index": index, "check_step": CHECK_STEP, "build_info": build_info,
            "creator": f"hexcache {__version__} (tests/data/make_golden.py)"}


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else OUT
    path = write_artefact(out, **small_artefact_inputs())
    print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
