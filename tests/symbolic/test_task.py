"""Task values: consistency checks, random tasks and the closed-form optimal plan length."""

import numpy as np
import pytest

from dmptamp.errors import InputError
from dmptamp.symbolic import (
    PickPlace,
    PlanValidationError,
    Task,
    TaskError,
    max_plan_length,
    optimal_plan_length,
    random_task,
    simulate_plan,
    task_with_plan_length,
    validate_plan,
)


def test_task_rejects_two_cubes_in_one_cell() -> None:
    with pytest.raises(TaskError, match="both in cell"):
        Task(2, 2, {"a": (0, 0), "b": (0, 0)}, {})


def test_task_rejects_off_grid_and_unknown_goal_cube() -> None:
    with pytest.raises(TaskError, match="off the 2x2 grid"):
        Task(2, 2, {"a": (2, 0)}, {})
    with pytest.raises(TaskError, match="unknown cube"):
        Task(2, 2, {"a": (0, 0)}, {"b": (1, 1)})


def test_task_rejects_reserved_names_and_crowded_goals() -> None:
    with pytest.raises(TaskError, match="not usable"):
        Task(2, 2, {"air": (0, 0)}, {})
    with pytest.raises(TaskError, match="leaves a cube nowhere"):
        Task(1, 2, {"a": (0, 0)}, {}, empty_goal_cells=((0, 0), (0, 1)))
    assert issubclass(TaskError, InputError)


def test_task_accepts_numpy_integer_cells() -> None:
    task = Task(3, 3, {"a": (np.int64(1), np.int64(2))}, {"a": [0, 0]})
    assert task.start["a"] == (1, 2) and type(task.start["a"][0]) is int
    assert task.goal["a"] == (0, 0)


def test_random_task_is_reproducible_and_names_every_cell() -> None:
    a = random_task(np.random.default_rng(3))
    b = random_task(np.random.default_rng(3))
    assert a == b
    assert len(a.start) == 8 and a.is_full_assignment
    assert len(a.empty_goal_cells) == 1
    assert set(a.goal.values()) | set(a.empty_goal_cells) == set(a.cells)


def test_random_task_generalises_to_other_grids() -> None:
    t = random_task(np.random.default_rng(0), n_rows=5, n_cols=5, n_cubes=24)
    assert len(t.cells) == 25 and len(t.cubes) == 24
    with pytest.raises(InputError):
        random_task(np.random.default_rng(0), n_rows=2, n_cols=2, n_cubes=5)


def test_simulate_plan_applies_and_rejects() -> None:
    start = {"a": (0, 0), "b": (0, 1)}
    end = simulate_plan(start, [PickPlace("a", (0, 0), (1, 0)), PickPlace("b", (0, 1), (0, 0))])
    assert end == {"a": (1, 0), "b": (0, 0)}
    assert start == {"a": (0, 0), "b": (0, 1)}  # not mutated
    with pytest.raises(PlanValidationError, match="holds cube"):
        simulate_plan(start, [PickPlace("a", (0, 0), (0, 1))])
    with pytest.raises(PlanValidationError, match="not"):
        simulate_plan(start, [PickPlace("a", (1, 1), (1, 0))])
    with pytest.raises(PlanValidationError, match="unknown cube"):
        simulate_plan(start, [PickPlace("z", (1, 1), (1, 0))])


def test_validate_plan_requires_the_goal() -> None:
    task = Task(2, 2, {"a": (0, 0)}, {"a": (1, 1)})
    with pytest.raises(PlanValidationError, match="does not reach the goal"):
        validate_plan(task, [PickPlace("a", (0, 0), (0, 1))])
    assert validate_plan(task, [PickPlace("a", (0, 0), (1, 1))]) == {"a": (1, 1)}


def test_optimal_plan_length_closed_form_small_cases() -> None:
    # a 2-cycle costs 3 moves, a path of two costs 2, an in-place cube nothing
    swap = Task(2, 2, {"a": (0, 0), "b": (0, 1)}, {"a": (0, 1), "b": (0, 0)})
    assert optimal_plan_length(swap) == 3
    path = Task(2, 2, {"a": (0, 0), "b": (0, 1)}, {"a": (0, 1), "b": (1, 1)})
    assert optimal_plan_length(path) == 2
    assert optimal_plan_length(Task(2, 2, {"a": (0, 0)}, {"a": (0, 0)})) == 0
    full = Task(1, 2, {"a": (0, 0), "b": (0, 1)}, {"a": (0, 1), "b": (0, 0)})
    with pytest.raises(TaskError, match="unsolvable"):
        optimal_plan_length(full)
    with pytest.raises(TaskError, match="goal cell for every cube"):
        optimal_plan_length(Task(2, 2, {"a": (0, 0)}, {}))


@pytest.mark.parametrize("n_moves", range(0, 13))
def test_task_with_plan_length_hits_every_reachable_length(n_moves: int) -> None:
    rng = np.random.default_rng(n_moves)
    task = task_with_plan_length(rng, n_moves)
    assert optimal_plan_length(task) == n_moves
    assert task.is_full_assignment and len(task.cubes) == 8


def test_task_with_plan_length_rejects_unreachable_lengths() -> None:
    assert max_plan_length(3, 3, 8) == 12
    with pytest.raises(InputError, match=r"possible: 0\.\.12"):
        task_with_plan_length(np.random.default_rng(0), 13)
