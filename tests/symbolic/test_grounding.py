"""The grounding cache: cached tasks equal pyperplan's grounding, plans match, no stale reuse."""

from pathlib import Path

import numpy as np
import pytest
from pyperplan.grounding import ground

import dmptamp.symbolic.planner as planner
from dmptamp.symbolic import (
    PlanStatus,
    Task,
    grounding,
    plan_task,
    random_task,
    task_with_plan_length,
)
from dmptamp.symbolic.pddl import DOMAIN_PDDL, UNTYPED_DOMAIN_PDDL, problem_pddl
from dmptamp.symbolic.strips import StripsTask

# a domain with a static predicate (adj), so the operators depend on the initial state
WALK_DOMAIN = """\
(define (domain walk)
  (:requirements :strips :typing)
  (:types place)
  (:predicates (at ?p - place) (adj ?a ?b - place) (visited ?p - place))
  (:action move
    :parameters (?a ?b - place)
    :precondition (and (at ?a) (adj ?a ?b))
    :effect (and (at ?b) (visited ?b) (not (at ?a)))))
"""


def walk_problem(edges: list[tuple[int, int]], goal: str, n: int = 4) -> str:
    places = " ".join(f"p{i}" for i in range(1, n + 1))
    adj = " ".join(f"(adj p{a} p{b}) (adj p{b} p{a})" for a, b in edges)
    return (
        f"(define (problem w) (:domain walk) (:objects {places} - place)\n"
        f"  (:init (at p1) {adj})\n  (:goal (and {goal})))\n"
    )


def untyped(problem: str) -> str:
    return problem.replace(" - cell", "").replace(" - cube", "")


def same_task(a: StripsTask, b: StripsTask) -> None:
    """Equal on every field the searches read (add_idx up to padding with the dummy fact)."""
    assert a.fact_names == b.fact_names and a.op_names == b.op_names
    assert (a.init, a.goal) == (b.init, b.goal)
    assert a.goal_idx.tolist() == b.goal_idx.tolist()
    assert (a.pre_mask, a.add_mask, a.del_mask, a.pre_lists) == (
        b.pre_mask,
        b.add_mask,
        b.del_mask,
        b.pre_lists,
    )
    for ra, rb in zip(a.add_idx.tolist(), b.add_idx.tolist(), strict=True):
        assert [f for f in ra if f != a.n_facts] == [f for f in rb if f != b.n_facts]
    for ra, rb in zip(a.pre_idx.tolist(), b.pre_idx.tolist(), strict=True):
        assert [f for f in ra if f != a.n_facts] == [f for f in rb if f != b.n_facts]


def check_against_pyperplan(domain: str, problem: str) -> grounding.Grounded:
    got = grounding.ground_problem(grounding.parse(domain, problem))
    ref = StripsTask.from_pyperplan(ground(grounding.parse(domain, problem, cache=False).problem))
    same_task(got.task, ref)
    return got


def test_cached_grounding_equals_pyperplan_on_cube_worlds() -> None:
    grounding.clear_caches()
    rng = np.random.default_rng(5)
    tasks = [random_task(rng, name=f"t{i}") for i in range(4)]
    tasks += [random_task(rng, 2, 3, 4), random_task(rng, 3, 4, 7)]
    tasks.append(Task(3, 3, {"a": (0, 0), "b": (1, 1)}, {"a": (2, 2)}, [(0, 1)]))  # partial
    for t in tasks:
        check_against_pyperplan(DOMAIN_PDDL, problem_pddl(t))
        check_against_pyperplan(UNTYPED_DOMAIN_PDDL, untyped(problem_pddl(t)))
    # the second pass over the same tasks reuses the operators
    for t in tasks:
        assert check_against_pyperplan(DOMAIN_PDDL, problem_pddl(t)).cached
    info = grounding.cache_info()
    assert (
        info["ground_hits"] >= len(tasks) and info["groundings"] <= grounding.MAX_CACHED_GROUNDINGS
    )


def test_static_facts_and_relevance_pruning_match_pyperplan() -> None:
    grounding.clear_caches()
    chain = [(1, 2), (2, 3), (3, 4)]
    for edges in (chain, [*chain, (1, 4)], [(1, 2)]):
        for goal in ("(at p4)", "(visited p2) (at p3)", "(visited p3)"):
            check_against_pyperplan(WALK_DOMAIN, walk_problem(edges, goal))
    # a goal fact no operator mentions (a static fact): the uncached route, still exact
    got = check_against_pyperplan(WALK_DOMAIN, walk_problem(chain, "(adj p1 p2)"))
    assert not got.cached


def test_example_pddl_files_ground_as_pyperplan_does() -> None:
    pddl = Path(__file__).resolve().parents[2] / "examples" / "pddl"
    blocks = (pddl / "blocksworld_domain.pddl").read_text()
    tower = (pddl / "blocksworld_tower4.pddl").read_text()
    assert len(check_against_pyperplan(blocks, tower).task.op_names) > 0
    assert check_against_pyperplan(blocks, tower).cached
    shelf = (pddl / "kitchen_shelf.pddl").read_text()
    check_against_pyperplan((pddl / "cube_world_untyped.pddl").read_text(), shelf)


def test_different_static_facts_never_reuse_operators() -> None:
    """Same domain and objects, other adjacency: the plans must follow the new edges."""
    grounding.clear_caches()

    def solve(edges: list[tuple[int, int]]):  # the cached pyperplan route of plan_task
        return planner._run_inprocess(
            planner._parse(WALK_DOMAIN, walk_problem(edges, "(at p4)")), "optimal", None
        )

    long, short = solve([(1, 2), (2, 3), (3, 4)]), solve([(1, 2), (1, 4)])
    assert long.status is PlanStatus.SOLVED and len(long.steps) == 3
    assert short.status is PlanStatus.SOLVED and short.steps == (("move", "p1", "p4"),)
    assert short.stats["grounding_cached"] == 0


@pytest.mark.parametrize("mode", ["satisficing", "optimal"])
def test_cached_and_uncached_calls_give_identical_plans(monkeypatch, mode: str) -> None:
    rng = np.random.default_rng(8)
    tasks = [task_with_plan_length(rng, n) for n in (3, 5, 7)]
    tasks += [random_task(rng, 2, 4, 5), random_task(rng, 4, 3, 9), random_task(rng)]
    grounding.clear_caches()
    monkeypatch.setattr(planner, "USE_GROUNDING_CACHE", False)
    uncached = [plan_task(t, mode, None, "inprocess") for t in tasks]
    assert grounding.cache_info()["groundings"] == 0
    monkeypatch.setattr(planner, "USE_GROUNDING_CACHE", True)
    first = [plan_task(t, mode, None, "inprocess") for t in tasks]
    again = [plan_task(t, mode, None, "inprocess") for t in reversed(tasks)][::-1]
    for u, f, a in zip(uncached, first, again, strict=True):
        assert u.solved and u.steps == f.steps == a.steps
        assert u.stats["ground_actions"] == f.stats["ground_actions"] == a.stats["ground_actions"]
        assert u.stats["expanded"] == f.stats["expanded"] == a.stats["expanded"]
    assert all(a.stats["grounding_cached"] == 1 for a in again)


def test_another_grid_or_cube_set_grounds_anew() -> None:
    grounding.clear_caches()
    base = Task(3, 3, {"c1": (0, 0), "c2": (0, 1)}, {"c1": (2, 2), "c2": (0, 0)})
    variants = [
        base,
        Task(3, 4, dict(base.start), dict(base.goal)),  # another grid
        Task(3, 3, {"c1": (0, 0), "c3": (0, 1)}, {"c1": (2, 2), "c3": (0, 0)}),  # other cubes
        Task(3, 3, {**base.start, "c4": (1, 1)}, dict(base.goal)),  # one cube more
    ]
    for t in variants:
        res = plan_task(t, "optimal", None, "inprocess")
        assert res.solved and res.stats["grounding_cached"] == 0
        assert {a.cube for a in res.actions} <= set(t.cubes)
    assert plan_task(variants[1], "optimal", None, "inprocess").stats["grounding_cached"] == 1
    # the untyped domain with the same objects is another grounding key
    prob = problem_pddl(base)
    typed = grounding.ground_problem(grounding.parse(DOMAIN_PDDL, prob))
    plain = grounding.ground_problem(grounding.parse(UNTYPED_DOMAIN_PDDL, untyped(prob)))
    assert typed.cached and not plain.cached


def test_parse_errors_are_pddl_errors() -> None:
    with pytest.raises(planner.PddlError):
        planner.plan_pddl(DOMAIN_PDDL, "(define (problem", engine="inprocess")


def test_a_cube_world_task_grounds_from_its_facts_as_from_its_parsed_text() -> None:
    """problem_facts is what pyperplan reads from problem_pddl, and the operators cached under
    its key give the task ground_problem gives on the parsed text (goals with empty cells and
    partially specified goals included); nothing cached under the key gives None."""
    from pyperplan.grounding import _get_partial_state

    from dmptamp.symbolic.pddl import problem_facts

    grounding.clear_caches()
    rng = np.random.default_rng(11)
    tasks = [random_task(rng, name=f"t{i}") for i in range(4)]
    tasks += [random_task(rng, 2, 3, 4), random_task(rng, 3, 4, 7)]
    tasks += [task_with_plan_length(rng, n) for n in (3, 6)]
    tasks.append(Task(3, 3, {"a": (0, 0), "b": (1, 1)}, {"a": (2, 2)}, [(0, 1)]))
    for t in tasks:
        facts = problem_facts(t)
        key = grounding.grounding_key(DOMAIN_PDDL, facts.objects, frozenset())
        if grounding.ground_cached(key, facts.init, facts.goal) is None:
            grounding.ground_problem(grounding.parse(DOMAIN_PDDL, problem_pddl(t)))  # primes
        parsed = grounding.parse(DOMAIN_PDDL, problem_pddl(t))
        p = parsed.problem
        objects = {**p.objects, **p.domain.constants}
        assert set(facts.objects) == {(name, typ.name) for name, typ in objects.items()}
        assert set(facts.init) == _get_partial_state(p.initial_state)
        assert set(facts.goal) == _get_partial_state(p.goal)
        got = grounding.ground_cached(key, facts.init, facts.goal)
        assert got is not None and got.cached
        same_task(got.task, grounding.ground_problem(parsed).task)
    grounding.clear_caches()
    facts = problem_facts(tasks[0])
    key = grounding.grounding_key(DOMAIN_PDDL, facts.objects, frozenset())
    assert grounding.ground_cached(key, facts.init, facts.goal) is None


def test_plan_task_skips_the_text_once_the_operators_are_cached(monkeypatch) -> None:
    """After the first call grounds a world's operators, plan_task writes and parses no PDDL
    for tasks on the same cells and cubes, and plans as the text route does."""
    rng = np.random.default_rng(12)
    tasks = [task_with_plan_length(rng, n) for n in (2, 4, 6)]
    grounding.clear_caches()
    via_text = []
    for t in tasks:
        monkeypatch.setattr(planner, "USE_GROUNDING_CACHE", False)
        via_text.append(plan_task(t, "satisficing", None, "inprocess"))
    monkeypatch.setattr(planner, "USE_GROUNDING_CACHE", True)
    first = plan_task(tasks[0], "satisficing", None, "inprocess")  # grounds and caches
    assert first.actions == via_text[0].actions

    def no_text(*args: object, **kwargs: object) -> None:
        raise AssertionError("parsed PDDL text although the operators were cached")

    monkeypatch.setattr(planner, "_parse", no_text)
    for t, ref in zip(tasks, via_text, strict=True):
        res = plan_task(t, "satisficing", None, "inprocess")
        assert res.status is PlanStatus.SOLVED and res.actions == ref.actions
