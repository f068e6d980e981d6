"""The slip experiment's runs on a Dask cluster (``hexcache experiment --scheduler``): the
experiment's set-up (config, robot, the cache artefact's arrays, scenario, footholds: about
1.3 MB for the default robot and a small cache) is sent to every worker once; each task is one
run, executed by hexsim's :func:`~hexsim.experiment.run.protocol.run_one` in a fresh forked
process on the worker (OMPL is seeded per run), and returns its row, traces and frames."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from hexcache import __version__
from hexcache.execute.cluster import ClusterError, ClusterExecutor
from hexcache.execute.forked import ForkedExecutor
from hexsim.experiment.run.protocol import MapRuns, Outcome, RunResult, run_one
from hexsim.experiment.run.runner import Setup
from hexsim.experiment.scenario.trial import Trial


def run_trial_task(setup: Setup, trial: Trial,
                   version: str) -> list[tuple[Outcome | str, np.ndarray | None]]:
    """On a worker: one run in a fresh forked process (a list of its one result)."""
    if version != __version__:
        raise ClusterError(f"this worker runs hexcache {__version__}, the experiment "
                           f"{version}: install the same version on every machine")

    def work(t: Trial) -> list[tuple[Outcome | str, np.ndarray | None]]:
        return [run_one(setup, t)]

    _, result = next(iter(ForkedExecutor(1).map_unordered(work, [(trial,)],
                                                          names=[f"running {trial.label}"])))
    return [result]


def runs_on_cluster(address: str) -> MapRuns:
    """The experiment's ``map_runs`` for the Dask scheduler at ``address``."""

    def map_runs(setups: list[Setup], runs: list[tuple[int, Trial]],
                 order: list[int]) -> Iterator[RunResult]:
        with ClusterExecutor(address) as cluster:
            refs = [cluster.scatter(setup) for setup in setups]
            for k, (out, frames) in cluster.map_unordered(
                    run_trial_task, [(refs[runs[i][0]], runs[i][1], __version__) for i in order],
                    names=[f"running {runs[i][1].label}" for i in order]):
                yield order[k], out, frames

    return map_runs
