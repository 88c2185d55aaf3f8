"""Planner calls on real engines: validity, optimality, statuses, re-planning, PDDL agreement."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmptamp.errors import InputError, RegistryError
from dmptamp.symbolic import (
    PlanStatus,
    Task,
    optimal_plan_length,
    plan_task,
    random_task,
    simulate_plan,
    task_with_plan_length,
    validate_plan,
)
from dmptamp.symbolic.pddl import DOMAIN_PDDL, problem_pddl

ENGINES = ["inprocess", "fast-downward"]


@pytest.mark.parametrize("engine", ENGINES)
def test_satisficing_plans_are_valid(engine: str) -> None:
    rng = np.random.default_rng(11)
    for _ in range(3):
        task = random_task(rng)
        res = plan_task(task, engine=engine)
        assert res.status is PlanStatus.SOLVED, res.message
        assert res.engine == engine
        validate_plan(task, res.actions)
        assert len(res.actions) >= optimal_plan_length(task)
        assert len(res.steps) == len(res.actions)
        assert res.planner_s > 0 and res.search_s is not None and res.search_s <= res.planner_s


@pytest.mark.parametrize("engine", ENGINES)
def test_optimal_mode_matches_the_closed_form(engine: str) -> None:
    rng = np.random.default_rng(5)
    for n_moves in (3, 7, 10):
        task = task_with_plan_length(rng, n_moves)
        res = plan_task(task, mode="optimal", engine=engine)
        assert res.status is PlanStatus.SOLVED and res.optimal
        assert len(res.actions) == n_moves == optimal_plan_length(task)


def test_closed_form_agrees_with_optimal_planner_on_random_tasks() -> None:
    rng = np.random.default_rng(2021)
    for _ in range(5):
        task = random_task(rng)
        res = plan_task(task, mode="optimal", engine="fast-downward")
        assert len(res.actions) == optimal_plan_length(task)


def test_start_at_goal_gives_zero_actions() -> None:
    task = random_task(np.random.default_rng(1))
    at_goal = dataclasses.replace(task, start=task.goal)
    res = plan_task(at_goal)
    assert res.status is PlanStatus.SOLVED and res.actions == ()


def test_replanning_from_an_observed_state() -> None:
    task = random_task(np.random.default_rng(4))
    first = plan_task(task)
    midway = simulate_plan(task.start, first.actions[:2])
    res = plan_task(dataclasses.replace(task, start=midway))
    assert res.status is PlanStatus.SOLVED
    assert task.goal_satisfied(simulate_plan(midway, res.actions))


@pytest.mark.parametrize("engine", ENGINES)
def test_unsolvable_full_grid(engine: str) -> None:
    cells = [(r, c) for r in range(2) for c in range(2)]
    start = {f"c{i}": cell for i, cell in enumerate(cells)}
    task = Task(2, 2, start, {"c0": (0, 1), "c1": (0, 0)})
    res = plan_task(task, engine=engine)
    assert res.status is PlanStatus.UNSOLVABLE and res.actions == ()


def test_partial_goal_and_empty_cells() -> None:
    task = Task(
        2, 3, {"a": (0, 0), "b": (0, 1), "c": (0, 2)}, {"a": (1, 2)}, empty_goal_cells=((0, 1),)
    )
    res = plan_task(task, engine="inprocess")
    assert res.status is PlanStatus.SOLVED
    final = validate_plan(task, res.actions)
    assert final["a"] == (1, 2) and (0, 1) not in final.values()


@pytest.mark.parametrize("engine", ENGINES)
def test_timeout_is_reported(engine: str) -> None:
    # 24 cubes on 5x5 need seconds (hundreds of expansions); 10 ms cannot do it
    task = random_task(np.random.default_rng(0), n_rows=5, n_cols=5, n_cubes=24)
    res = plan_task(task, engine=engine, timeout=0.01)
    assert res.status is PlanStatus.TIMEOUT, res.message
    assert res.actions == ()


def test_bad_arguments_are_input_errors() -> None:
    task = random_task(np.random.default_rng(0))
    with pytest.raises(InputError, match="valid modes"):
        plan_task(task, mode="fastest")
    with pytest.raises(RegistryError, match="available planner engines"):
        plan_task(task, engine="lama")
    with pytest.raises(InputError, match="timeout"):
        plan_task(task, timeout=0)


def test_written_pddl_equals_the_up_model() -> None:
    """The PDDL text and the unified-planning model are the same problem (same optimum)."""
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner, PlanValidator

    from dmptamp.symbolic.model import silence_credits, up_problem

    silence_credits()
    task = task_with_plan_length(np.random.default_rng(9), 6)
    parsed = PDDLReader().parse_problem_string(DOMAIN_PDDL, problem_pddl(task))
    built = up_problem(task)
    with OneshotPlanner(name="fast-downward-opt") as planner:
        res = planner.solve(parsed, timeout=60)
    assert res.plan is not None, (res.status, [m.message for m in res.log_messages or ()])
    plan = res.plan
    assert len(plan.actions) == 6
    with PlanValidator(problem_kind=built.kind) as validator:
        # the plan found on the parsed text is valid on the built model
        names = {o.name: o for o in built.all_objects}
        from unified_planning.plans import ActionInstance, SequentialPlan

        act = built.action("pickplace")
        moved = SequentialPlan(
            [
                ActionInstance(act, [names[p.object().name] for p in a.actual_parameters])
                for a in plan.actions
            ]
        )
        assert validator.validate(built, moved).status.name == "VALID"


@settings(max_examples=25, deadline=None)
@given(
    st.integers(1, 4),
    st.integers(1, 4),
    st.data(),
)
def test_any_consistent_task_gets_a_valid_plan_or_a_proof(n_rows: int, n_cols: int, data) -> None:
    n_cells = n_rows * n_cols
    n_cubes = data.draw(st.integers(0, n_cells))
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    task = random_task(rng, n_rows, n_cols, n_cubes)
    keep = data.draw(st.lists(st.sampled_from(task.cubes), unique=True)) if n_cubes else []
    partial = dataclasses.replace(task, goal={k: task.goal[k] for k in keep}, empty_goal_cells=())
    for t in (task, partial):
        res = plan_task(t, engine="inprocess")
        if res.status is PlanStatus.SOLVED:
            validate_plan(t, res.actions)
        else:
            # the only unsolvable consistent tasks: no free cell and something must move
            assert res.status is PlanStatus.UNSOLVABLE
            assert n_cubes == n_cells and not t.goal_satisfied(t.start)


def test_concurrent_fast_downward_calls_from_one_directory(tmp_path) -> None:
    """Two processes planning from one working directory must not share FD's output.sas."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from dmptamp.symbolic import plan_task, random_task, validate_plan\n"
        "rng = np.random.default_rng(int(sys.argv[1]))\n"
        "for _ in range(3):\n"
        "    t = random_task(rng)\n"
        "    r = plan_task(t, engine='fast-downward')\n"
        "    assert r.solved, r.message\n"
        "    validate_plan(t, r.actions)\n"
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(seed)], cwd=tmp_path, stderr=subprocess.PIPE, text=True
        )
        for seed in (1, 2)
    ]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    assert list(tmp_path.iterdir()) == []


def test_larger_world_5x5_with_24_cubes_plans() -> None:
    task = random_task(np.random.default_rng(24), n_rows=5, n_cols=5, n_cubes=24)
    res = plan_task(task)  # auto: in-process lazy GBFS + hFF
    assert res.status is PlanStatus.SOLVED and res.engine == "inprocess"
    validate_plan(task, res.actions)
    assert len(res.actions) >= optimal_plan_length(task)


def test_a_plan_that_fails_validation_is_never_returned(monkeypatch) -> None:
    """A planner answer that breaks the model (here: a forged one) ends as INVALID_PLAN."""
    import dmptamp.symbolic.planner as planner

    task = Task(2, 2, {"a": (0, 0), "b": (0, 1)}, {"a": (1, 1)})

    def forged(problem, mode, deadline, t0=None):
        steps = (("pickplace", "cell-0-0", "cell-0-1", "a"),)  # onto b's cell
        return planner._Outcome(PlanStatus.SOLVED, steps, 0.0, "forged", {})

    monkeypatch.setattr(planner, "_run_inprocess", forged)
    res = plan_task(task, engine="inprocess")
    assert res.status is PlanStatus.INVALID_PLAN
    assert res.actions == () and res.steps == () and "holds cube b" in res.message
