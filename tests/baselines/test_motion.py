"""The OMPL RRT-Connect wrapper on toy validity functions (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from dmptamp.baselines.idtmp.motion import MotionStatus, rrt_connect, seed_ompl
from dmptamp.errors import BaselineError

BOUNDS = np.array([[0.0, 1.0], [0.0, 1.0]])


def _outside_disc(q: np.ndarray) -> bool:
    return bool(np.hypot(q[0] - 0.5, q[1] - 0.5) > 0.25)


def _wall(q: np.ndarray) -> bool:  # a thin wall at x = 0.5 with a gap at the top
    return not (0.495 < q[0] < 0.505 and q[1] < 0.8)


@pytest.mark.parametrize("valid", [_outside_disc, _wall])
def test_path_is_valid_dense_and_joins_start_to_goal(valid) -> None:  # type: ignore[no-untyped-def]
    seed_ompl(1)
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.2])
    plan = rrt_connect(valid, start, goal, BOUNDS, timeout_s=2.0, max_step=0.01)
    assert plan.status is MotionStatus.SUCCESS
    np.testing.assert_allclose(plan.qs[0], start)
    np.testing.assert_allclose(plan.qs[-1], goal)
    assert np.all(np.abs(np.diff(plan.qs, axis=0)) <= 0.01 + 1e-12)
    assert all(valid(q) for q in plan.qs)
    assert plan.n_checks > 0 and plan.planning_s >= 0


def test_invalid_start_and_goal_are_reported() -> None:
    centre = np.array([0.5, 0.5])
    assert rrt_connect(_outside_disc, centre, np.zeros(2), BOUNDS).status is (
        MotionStatus.INVALID_START
    )
    assert rrt_connect(_outside_disc, np.zeros(2), centre, BOUNDS).status is (
        MotionStatus.INVALID_GOAL
    )


def test_unreachable_goal_times_out() -> None:
    def boxed(q: np.ndarray) -> bool:  # the goal sits inside a closed ring
        r = np.hypot(q[0] - 0.7, q[1] - 0.7)
        return not 0.1 < r < 0.15

    plan = rrt_connect(boxed, np.array([0.1, 0.1]), np.array([0.7, 0.7]), BOUNDS, timeout_s=0.2)
    assert plan.status is MotionStatus.TIMEOUT
    assert plan.qs.shape == (0, 2)


def test_seeded_queries_repeat() -> None:
    paths = []
    for _ in range(2):
        seed_ompl(5)
        plan = rrt_connect(
            _outside_disc, np.array([0.1, 0.1]), np.array([0.9, 0.9]), BOUNDS, simplify_s=0.0
        )
        paths.append(plan.qs)
    np.testing.assert_array_equal(paths[0], paths[1])


def test_shape_mismatch_raises() -> None:
    with pytest.raises(BaselineError, match="shapes"):
        rrt_connect(_outside_disc, np.zeros(2), np.zeros(3), BOUNDS)
