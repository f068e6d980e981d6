"""The cache build behind ``hexcache build``: gait cycle -> seeds -> RRT forest in M_stable ->
KD index -> artefact."""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hexcache import __version__
from hexcache.build.cycle_file import read_cycle
from hexcache.build.interrupt import Interrupt, interrupt_on_signals
from hexcache.build.writer import write_artefact
from hexcache.forest import ForestParams, cycle_box, grow_forest
from hexcache.forest.tree import trees_per_process
from hexcache.output import prepare_file
from hexcache.validity import SLOWER_NOTE, validity_for
from hexgait import TripodGait
from hexrun.artefact.resolution import edge_resolution
from hexrun.config import MODES, HexstabConfig
from hexrun.cycle import Cycle, check_cycle_stable
from hexrun.errors import ConfigError
from hexrun.index import KDIndex
from hexrun.model.robot import build_robot


class BuildReport(NamedTuple):
    """What a build produced: counts, timings [s] and the file."""

    path: Path
    n_points: int
    n_trees: int
    forest_seconds: float
    total_seconds: float
    nodes_per_second: float
    check_step: float
    file_bytes: int


def seed_indices(phase: np.ndarray, n_seeds: int) -> np.ndarray:
    """Indices of the cycle samples nearest to the phases k / n_seeds (circular distance)."""
    if n_seeds > len(phase):
        raise ConfigError("build.seeds", n_seeds, f"at most the cycle's {len(phase)} samples")
    targets = np.arange(n_seeds) / n_seeds
    gap = np.abs(phase[None, :] - targets[:, None])
    gap = np.minimum(gap, 1.0 - gap)
    idx = np.argmin(gap, axis=1)
    if len(np.unique(idx)) != n_seeds:
        raise ConfigError("build.seeds", n_seeds, "fewer seeds than distinct cycle samples")
    return idx.astype(np.int64)


def build_cache(
    config: HexstabConfig,
    out: Path,
    *,
    cycle_path: Path | None = None,
    seeds: int | None = None,
    nodes_per_tree: int | None = None,
    seed: int | None = None,
    jobs: int | None = None,
    mode: str | None = None,
    progress: Callable[[int, int, int, float], None] | None = None,
    notice: Callable[[str], None] | None = None,
    scheduler: str | None = None,
) -> BuildReport:
    """Build the stable-configuration cache and write it atomically to ``out``.

    Arguments left as None come from the config's ``[build]`` and ``[constraints]`` tables.
    ``notice`` receives one line when the build falls back to hexrun's (slower) numpy checks
    because numba is not installed; the artefact is the same either way. With ``scheduler``
    (a Dask scheduler's address) the trees grow on that cluster's workers instead of ``jobs``
    local processes; the artefact is the same (docs/cluster.md).

    Raises:
        HexstabError: a bad config or cycle, a cycle outside M_stable, an unwritable output,
            a failed or killed worker. No partial output file is left behind, and a file
            already at ``out`` is replaced only by a complete new one.
        KeyboardInterrupt: Ctrl-C or SIGTERM (see :func:`interrupt_on_signals`); the
            workers are stopped and nothing is written.
    """
    with interrupt_on_signals() as interrupt:
        return _build(config, out, cycle_path=cycle_path, seeds=seeds,
                      nodes_per_tree=nodes_per_tree, seed=seed, jobs=jobs, mode=mode,
                      progress=progress, notice=notice, scheduler=scheduler,
                      interrupt=interrupt)


def _build(config: HexstabConfig, out: Path, *, cycle_path: Path | None, seeds: int | None,
           nodes_per_tree: int | None, seed: int | None, jobs: int | None, mode: str | None,
           progress: Callable[[int, int, int, float], None] | None,
           notice: Callable[[str], None] | None, scheduler: str | None,
           interrupt: Interrupt) -> BuildReport:
    t0 = time.perf_counter()
    out = Path(out)
    prepare_file(out)
    mode = mode or config.constraints.mode
    if mode not in MODES:
        raise ConfigError("--mode", mode, f"one of {', '.join(MODES)}")
    b = config.build
    n_seeds = b.seeds if seeds is None else seeds
    n_nodes = b.nodes_per_tree if nodes_per_tree is None else nodes_per_tree
    master = b.seed if seed is None else seed
    if n_seeds < 1 or n_nodes < 1 or master < 0:
        raise ConfigError("build", {"seeds": n_seeds, "nodes_per_tree": n_nodes, "seed": master},
                          "seeds >= 1, nodes_per_tree >= 1, seed >= 0")
    robot = build_robot(config, mode=mode)
    cycle: Cycle = (read_cycle(cycle_path, robot.model.joint_names) if cycle_path is not None
                    else TripodGait(robot, config.gait).cycle())
    check_cycle_stable(robot.cmap, cycle)
    idx = seed_indices(cycle.phase, n_seeds)
    resolution = edge_resolution(robot.cmap, cycle.q, b.tip_resolution)
    lower, upper = cycle_box(cycle.q, b.bounds_margin, robot.model.lower, robot.model.upper)
    params = ForestParams(nodes_per_tree=n_nodes, seed=master, step=b.range,
                          check_step=resolution.step, lower=lower, upper=upper)
    validity = None
    if scheduler is None:  # a cluster's workers choose their own checks
        validity = validity_for(robot.cmap)  # compiles the kernel, or loads numba's cache
        if validity.name == "numpy" and notice is not None:
            notice(SLOWER_NOTE)
    t_forest = time.perf_counter()
    forest = grow_forest(robot.cmap, cycle.q[idx], params, jobs=jobs, progress=progress,
                         validity=validity, scheduler=scheduler)
    forest_seconds = time.perf_counter() - t_forest
    interrupt.check()
    index = KDIndex.build(forest.points)
    build_info = {
        "mode": mode, "seeds": n_seeds, "nodes_per_tree": n_nodes, "seed": master,
        "planner": "ompl.geometric.RRT", "goal_bias": 0.0, "range_rad": b.range,
        "check_step_rad": resolution.step, "tip_resolution_m": resolution.tip_resolution,
        "tip_lipschitz_m_per_rad": resolution.lipschitz, "lipschitz_safety": resolution.safety,
        "bounds_margin_rad": b.bounds_margin, "bounds_lower": lower.tolist(),
        "bounds_upper": upper.tolist(),
        "cycle_source": str(cycle_path) if cycle_path is not None else "generated",
        "forest_seconds": forest_seconds,
        "executor": "local" if scheduler is None else "dask",
        "jobs": (jobs or os.cpu_count()) if scheduler is None else None,
        "validity_checks": validity.name if validity is not None else "per cluster worker",
        "trees_per_process": trees_per_process(n_nodes),
        "motions_checked": int(forest.stats[:, 0].sum()),
        "states_checked": int(forest.stats[:, 1].sum()),
    }
    interrupt.check()  # the last moment a stop leaves the earlier artefact in place
    # config_json records what was built: the command line's overrides included
    effective = dataclasses.replace(
        config, build=dataclasses.replace(b, seeds=n_seeds, nodes_per_tree=n_nodes, seed=master),
        constraints=dataclasses.replace(config.constraints, mode=mode))
    path = write_artefact(out, config=effective, robot=robot, cycle=cycle, seed_index=idx,
                          forest=forest, index=index, check_step=resolution.step,
                          build_info=build_info, creator=f"hexcache {__version__}")
    total = time.perf_counter() - t0
    return BuildReport(path=path, n_points=len(forest.points), n_trees=n_seeds,
                       forest_seconds=forest_seconds, total_seconds=total,
                       nodes_per_second=len(forest.points) / forest_seconds,
                       check_step=resolution.step, file_bytes=path.stat().st_size)
