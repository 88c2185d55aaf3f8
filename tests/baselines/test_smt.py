"""The incremental SMT task layer: shortest valid plans, failure cuts, horizon bookkeeping."""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
import pytest

from dmptamp.baselines.idtmp.smt import SmtStatus, SmtTaskPlanner
from dmptamp.errors import BaselineError
from dmptamp.symbolic.task import Cell, PickPlace, Task


def _apply(state: dict[str, Cell], plan: tuple[PickPlace, ...]) -> dict[str, Cell]:
    state = dict(state)
    for a in plan:
        assert state[a.cube] == a.from_cell, f"{a}: cube not at its from cell"
        assert a.to_cell not in state.values(), f"{a}: target cell occupied"
        state[a.cube] = a.to_cell
    return state


def _bfs_length(task: Task) -> int:
    start = tuple(sorted(task.start.items()))
    goal = dict(task.goal)
    seen = {start}
    queue = deque([(start, 0)])
    while queue:
        state, d = queue.popleft()
        where = dict(state)
        if all(where[c] == g for c, g in goal.items()):
            return d
        free = [c for c in task.cells if c not in where.values()]
        for cube, cell in itertools.product(where, free):
            nxt = tuple(sorted({**where, cube: cell}.items()))
            if nxt not in seen:
                seen.add(nxt)
                queue.append((nxt, d + 1))
    raise AssertionError("unsolvable")


def _random_task(rng: np.random.Generator, n_rows: int, n_cols: int, n_cubes: int) -> Task:
    cells = [(r, c) for r in range(n_rows) for c in range(n_cols)]
    p, q = rng.permutation(len(cells)), rng.permutation(len(cells))
    start = {f"cube{i + 1}": cells[p[i]] for i in range(n_cubes)}
    goal = {f"cube{i + 1}": cells[q[i]] for i in range(n_cubes)}
    return Task(n_rows, n_cols, start, goal)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("invariants", [False, True])
def test_plan_is_valid_and_shortest(seed: int, invariants: bool) -> None:
    task = _random_task(np.random.default_rng(seed), 2, 3, 5)
    planner = SmtTaskPlanner(task, seed=seed, invariants=invariants)
    result = planner.next_plan()
    assert result.status is SmtStatus.SAT
    end = _apply(dict(task.start), result.actions)
    assert all(end[c] == g for c, g in task.goal.items())
    assert len(result.actions) == _bfs_length(task) == result.horizon
    assert planner.n_checks == result.horizon  # one UNSAT check per shorter horizon


def test_goal_already_true_gives_empty_plan() -> None:
    task = Task(2, 2, {"cube1": (0, 0)}, {"cube1": (0, 0)})
    result = SmtTaskPlanner(task).next_plan()
    assert result.status is SmtStatus.SAT
    assert result.actions == ()


def test_failure_cut_forbids_the_action_from_that_state() -> None:
    task = Task(2, 2, {"cube1": (0, 0), "cube2": (0, 1)}, {"cube1": (0, 1), "cube2": (0, 0)})
    planner = SmtTaskPlanner(task, seed=0)
    first = planner.next_plan()
    assert first.status is SmtStatus.SAT and len(first.actions) == 3
    start_state = {cell: None for cell in task.cells} | {c: x for x, c in task.start.items()}
    planner.add_failure_cut(start_state, first.actions[0])
    second = planner.next_plan()
    assert second.status is SmtStatus.SAT
    assert second.actions[0] != first.actions[0]
    _apply(dict(task.start), second.actions)


def test_cuts_are_dropped_when_the_horizon_grows() -> None:
    task = Task(1, 3, {"cube1": (0, 0)}, {"cube1": (0, 2)})
    planner = SmtTaskPlanner(task, seed=0)
    start_state = {(0, 0): "cube1", (0, 1): None, (0, 2): None}
    result = planner.next_plan()
    assert result.horizon == 1
    planner.add_failure_cut(start_state, PickPlace("cube1", (0, 0), (0, 2)))
    result = planner.next_plan()  # the only 1-move plan is cut: UNSAT at 1, the cut is popped
    assert result.status is SmtStatus.SAT and result.horizon == 2
    assert _apply(dict(task.start), result.actions)["cube1"] == (0, 2)
    assert planner.n_cuts == 1 and planner.n_checks == 3


def test_unsolvable_within_max_horizon_is_exhausted() -> None:
    task = Task(2, 2, {"a": (0, 0), "b": (0, 1), "c": (1, 0)}, {"a": (1, 1), "b": (1, 0)})
    result = SmtTaskPlanner(task, max_horizon=1).next_plan()
    assert result.status is SmtStatus.EXHAUSTED


def test_expired_deadline_is_a_timeout() -> None:
    task = _random_task(np.random.default_rng(1), 3, 3, 8)
    result = SmtTaskPlanner(task).next_plan(deadline=0.0)
    assert result.status is SmtStatus.TIMEOUT


def test_cut_outside_scope_and_unknown_action_raise() -> None:
    task = Task(1, 2, {"a": (0, 0)}, {"a": (0, 1)})
    planner = SmtTaskPlanner(task)
    with pytest.raises(BaselineError, match="outside"):
        planner.add_failure_cut({}, PickPlace("a", (0, 0), (0, 1)))
    planner.next_plan()
    with pytest.raises(BaselineError, match="not a ground action"):
        planner.add_failure_cut({}, PickPlace("zz", (0, 0), (0, 1)))


def test_seeded_runs_are_reproducible() -> None:
    task = _random_task(np.random.default_rng(4), 2, 3, 5)
    plans = [SmtTaskPlanner(task, seed=7).next_plan().actions for _ in range(2)]
    assert plans[0] and plans[0] == plans[1]


def test_single_cell_world_has_no_actions() -> None:
    task = Task(1, 1, {"a": (0, 0)}, {"a": (0, 0)})
    assert SmtTaskPlanner(task).next_plan().actions == ()
