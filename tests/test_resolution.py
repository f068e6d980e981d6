"""The edge-check step (hexrun.artefact.resolution): no foot tip moves more than the tip resolution
between two checked states of an edge near the cycle (issue 12, item 8)."""

from __future__ import annotations

import numpy as np
import pytest

from hexgait import TripodGait
from hexrun.artefact.resolution import edge_resolution
from hexrun.model.robot import Robot
from hexrun.recovery.problem import edge_states


@pytest.fixture(scope="module")
def cycle_q(robot: Robot, default_config: object) -> np.ndarray:
    return TripodGait(robot, default_config.gait).cycle(100).q  # type: ignore[attr-defined]


def test_no_tip_moves_more_than_the_resolution_between_checked_states(
        robot: Robot, cycle_q: np.ndarray) -> None:
    res = edge_resolution(robot.cmap, cycle_q, 0.003)
    assert res.step == pytest.approx(0.003 / (res.safety * res.lipschitz))
    assert 0 < res.step < 0.05
    rng = np.random.default_rng(4)
    worst, edges = 0.0, 0
    for _ in range(300):  # edges as the forest grows them: 0.05 rad long, near the cycle
        a = cycle_q[rng.integers(len(cycle_q))] + rng.normal(0, 0.03, robot.model.nq)
        u = rng.normal(size=robot.model.nq)
        b = a + 0.05 * u / np.linalg.norm(u)
        Q = edge_states(a, b, res.step)
        st = robot.cmap.predict(Q)
        same = np.all(st.support.contact[1:] == st.support.contact[:-1], axis=1)  # no switch
        moved = np.linalg.norm(np.diff(st.tips_in_local, axis=0), axis=-1).max(axis=1)
        worst = max(worst, float(moved[same].max(initial=0.0)))
        edges += 1
    assert edges == 300 and 0 < worst <= 0.003


def test_a_finer_resolution_gives_a_finer_step(robot: Robot, cycle_q: np.ndarray) -> None:
    coarse = edge_resolution(robot.cmap, cycle_q, 0.003)
    fine = edge_resolution(robot.cmap, cycle_q, 0.001)
    assert fine.step == pytest.approx(coarse.step / 3)
    assert fine.lipschitz == coarse.lipschitz  # the same measurement (same seed)
