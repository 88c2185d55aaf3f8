"""Task planning of cube-world tasks (:func:`plan_task`) through general STRIPS planners.

Engines (registry :data:`ENGINES`):

* ``inprocess`` — in-process: pyperplan's PDDL parser and grounder; satisficing: lazy GBFS with
  hFF and preferred operators on a bitmask STRIPS form (:mod:`dmptamp.symbolic.strips`);
  optimal: A* with deferred evaluation and a vectorised LM-cut on the same form. No process
  start, and the parsed domain and the ground operators are reused across calls with the same
  domain, objects and static facts (:mod:`dmptamp.symbolic.grounding`; exact, the same plans as
  grounding afresh); a task whose operators are cached is grounded from its facts, its PDDL text
  neither written nor parsed. Thesis-size problems plan in under a millisecond warm.
* ``fast-downward`` — Fast Downward (Helmert, JAIR 2006) through unified-planning
  (``up-fast-downward``): ``fast-downward`` (LAMA-first) when satisficing, ``fast-downward-opt``
  (A* + LM-cut) when optimal. About 0.15 s of process start and translation per call; scales to
  large problems.
* ``auto`` — ``inprocess`` for small problems, ``fast-downward`` for large ones; the size limits
  :data:`AUTO_MAX_GROUND_ACTIONS` come from ``benchmarks/bench_plan.py``.

Every plan is validated on the model before it is returned
(:func:`dmptamp.symbolic.validate.validate_plan`); a plan that fails validation gives status
``INVALID_PLAN``, never a plan.

PDDL files written elsewhere go another route (Fast Downward's translator as the reader, a
plain-Python search, Fast Downward for large or long searches, a lifted validator):
:func:`plan_pddl` and :func:`read_pddl`, from :mod:`dmptamp.symbolic.pddlplan`, are re-exported
here.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import tempfile
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from dmptamp.symbolic import grounding
from dmptamp.symbolic.grounding import ParsedProblem
from dmptamp.symbolic.pddl import DOMAIN_PDDL, parse_cell_name, problem_facts, problem_pddl
from dmptamp.symbolic.pddlplan import plan_pddl, read_pddl
from dmptamp.symbolic.results import (
    ENGINES,
    MODES,
    Mode,
    PddlError,
    PlanResult,
    PlanStatus,
    check_args,
)
from dmptamp.symbolic.search import SearchOutcome, best_first_search
from dmptamp.symbolic.strips import astar_lmcut, lazy_gbfs_ff
from dmptamp.symbolic.task import PickPlace, Task
from dmptamp.symbolic.validate import PlanValidationError, validate_plan

__all__ = [
    "AUTO_MAX_GROUND_ACTIONS",
    "ENGINES",
    "MODES",
    "Mode",
    "PddlError",
    "PlanResult",
    "PlanStatus",
    "plan_pddl",
    "plan_task",
    "read_pddl",
]

log = logging.getLogger(__name__)

#: how plan_task's plans are validated (PlanResult.validation).
VALIDATION = "validated on the cube-world model (validate_plan)"

#: ``auto`` uses ``inprocess`` while the grounded action count (cells² x cubes for the cube world)
#: stays at or below this, else ``fast-downward`` (benchmarks/bench_plan.py).
AUTO_MAX_GROUND_ACTIONS = {"satisficing": 50_000, "optimal": 16_000}


#: search of the in-process engine in satisficing mode (benchmarks/bench_plan.py compares them):
#: ``lazy-gbfs-ff`` (dmptamp.symbolic.strips: bitmask states, vectorised hFF), or ``lazy-gbfs`` /
#: ``gbfs`` (dmptamp.symbolic.search with pyperplan's hFF).
SATISFICING_SEARCH = "lazy-gbfs-ff"
#: search of the in-process engine in optimal mode: ``astar-lmcut`` (dmptamp.symbolic.strips:
#: A* with deferred evaluation, vectorised LM-cut) or ``astar`` (dmptamp.symbolic.search with
#: pyperplan's LM-cut).
OPTIMAL_SEARCH = "astar-lmcut"
#: reuse parsed domains and grounded operators across calls (dmptamp.symbolic.grounding; exact:
#: the same plans as grounding from scratch). False grounds every call from scratch.
USE_GROUNDING_CACHE = True


@dataclass(frozen=True)
class _Outcome:
    """An engine's raw answer before validation."""

    status: PlanStatus
    steps: tuple[tuple[str, ...], ...]
    search_s: float | None
    message: str
    stats: dict[str, int]


def _split_step(text: str) -> tuple[str, ...]:
    return tuple(text.strip().strip("()").split())


# --- engine: inprocess (pyperplan parser and grounder, dmptamp search) ------------------------


def _pyperplan_parse(domain_text: str, problem_text: str) -> Any:
    """The pyperplan problem of the two texts (the parsed domain is cached by its text)."""
    return _parse(domain_text, problem_text).problem


def _parse(domain_text: str, problem_text: str) -> ParsedProblem:
    try:
        return grounding.parse(domain_text, problem_text, cache=USE_GROUNDING_CACHE)
    except grounding.PddlParseError as exc:
        raise PddlError(str(exc)) from None


def _bitmask_search(mode: str) -> bool:
    """Whether ``mode``'s in-process search runs on the bitmask form (else on pyperplan's)."""
    if mode == "optimal":
        return OPTIMAL_SEARCH == "astar-lmcut"
    return SATISFICING_SEARCH == "lazy-gbfs-ff"


def _plan_inprocess(task: Task, mode: str, deadline: float | None) -> _Outcome:
    """The in-process engine on a cube-world task. When its operators are cached
    (:func:`dmptamp.symbolic.grounding.ground_cached`, keyed by the task's objects) the task is
    grounded from its facts, else its PDDL text is written and parsed first; the same task and
    plans either way."""
    if USE_GROUNDING_CACHE and _bitmask_search(mode):
        t0 = time.perf_counter()
        objects, init, goal = problem_facts(task)
        # the domain's one predicate changes in every action: no static facts
        key = grounding.grounding_key(DOMAIN_PDDL, objects, frozenset())
        grounded = grounding.ground_cached(key, init, goal)
        if grounded is not None:
            return _run_inprocess(grounded, mode, deadline, t0)
    return _run_inprocess(_parse(DOMAIN_PDDL, problem_pddl(task)), mode, deadline)


def _run_inprocess(
    problem: ParsedProblem | grounding.Grounded,
    mode: str,
    deadline: float | None,
    t0: float | None = None,
) -> _Outcome:
    """Ground ``problem`` and search; a problem grounded already (on the bitmask form) was
    grounded from ``t0`` on (:func:`time.perf_counter`), which the grounding time counts from."""
    from pyperplan.grounding import ground  # type: ignore[import-untyped]
    from pyperplan.heuristics.lm_cut import LmCutHeuristic  # type: ignore[import-untyped]
    from pyperplan.heuristics.relaxation import hFFHeuristic  # type: ignore[import-untyped]

    bitmask = _bitmask_search(mode)
    t0 = time.perf_counter() if t0 is None else t0
    pp_task: Any = None
    cached = False
    try:
        if bitmask:
            grounded = (
                problem
                if isinstance(problem, grounding.Grounded)
                else grounding.ground_problem(problem, cache=USE_GROUNDING_CACHE)
            )
            strips, cached = grounded.task, grounded.cached
            n_ops, solved_at_start = len(strips.op_names), strips.goal & strips.init == strips.goal
        else:  # the pyperplan-object searches (benchmarks/bench_plan.py compares them)
            assert isinstance(problem, ParsedProblem), "a grounded problem is on the bitmask form"
            pp_task = ground(problem.problem)
            n_ops, solved_at_start = len(pp_task.operators), pp_task.goals <= pp_task.initial_state
    except Exception as exc:
        return _Outcome(PlanStatus.ERROR, (), None, f"pyperplan grounding failed: {exc}", {})
    ground_s = time.perf_counter() - t0
    if deadline is not None and time.perf_counter() > deadline:
        return _Outcome(
            PlanStatus.TIMEOUT, (), None, f"timed out while grounding ({ground_s:.3f} s)", {}
        )
    if solved_at_start:
        stats = {"ground_actions": n_ops, "expanded": 0, "evaluated": 0}
        return _Outcome(PlanStatus.SOLVED, (), 0.0, "the start satisfies the goal", stats)
    if mode == "optimal" and bitmask:
        algorithm = "astar+lmcut"
        res = astar_lmcut(strips, deadline)
    elif mode == "optimal":
        algorithm = "astar+pyperplan-lmcut"
        res = best_first_search(pp_task, LmCutHeuristic(pp_task), "astar", deadline)
    elif bitmask:
        algorithm = "lazy-gbfs+ff"
        res = lazy_gbfs_ff(strips, deadline)
    else:
        algorithm = f"{SATISFICING_SEARCH}+pyperplan-hff"
        res = best_first_search(pp_task, hFFHeuristic(pp_task), SATISFICING_SEARCH, deadline)
    stats = {
        "ground_actions": n_ops,
        "expanded": res.expanded,
        "evaluated": res.evaluated,
        "grounding_cached": int(cached),
    }
    how = f"{algorithm}, grounding {ground_s:.4f} s{' (cached)' if cached else ''}"
    if res.outcome is SearchOutcome.SOLVED:
        steps = tuple(_split_step(op) for op in res.operators)
        return _Outcome(PlanStatus.SOLVED, steps, res.search_s, how, stats)
    if res.outcome is SearchOutcome.TIMEOUT:
        return _Outcome(PlanStatus.TIMEOUT, (), res.search_s, f"timed out ({how})", stats)
    return _Outcome(
        PlanStatus.UNSOLVABLE, (), res.search_s, f"search space exhausted ({how})", stats
    )


# --- engine: Fast Downward through unified-planning ---------------------------------------------

_FD_SEARCH_TIME = re.compile(r"Search time:\s*([0-9.eE+-]+)s")
_FD_EXPANDED = re.compile(r"Expanded (\d+) state")
_FD_EVALUATED = re.compile(r"Evaluated (\d+) state")


@contextlib.contextmanager
def _private_cwd() -> Iterator[None]:
    """Run the block in a fresh temporary working directory, then restore the old one.

    Fast Downward's driver writes its translator output ``output.sas`` into the current
    directory and up-fast-downward offers no way to move it, so two planner calls from one
    directory at the same time (two test runs, a benchmark beside an experiment) overwrite each
    other's file and get another problem's plan or none. (Process-global: not thread-safe.)
    """
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="dmptamp-fd-") as tmp:
        os.chdir(tmp)
        try:
            yield
        finally:
            os.chdir(old)


def _run_fast_downward(up_problem: Any, mode: str, timeout: float | None) -> _Outcome:
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    get_environment().credits_stream = None
    name = "fast-downward-opt" if mode == "optimal" else "fast-downward"
    with (
        _private_cwd(),
        OneshotPlanner(name=name) as planner,
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore")
        try:
            res = planner.solve(up_problem, timeout=timeout)
        except Exception as exc:  # unsupported problem kinds and engine crashes
            return _Outcome(PlanStatus.ERROR, (), None, f"{name} failed: {exc}", {})
    logs = "\n".join(m.message for m in res.log_messages or ())
    m = _FD_SEARCH_TIME.findall(logs)
    search_s = float(m[-1]) if m else None
    stats: dict[str, int] = {}
    for key, rx in (("expanded", _FD_EXPANDED), ("evaluated", _FD_EVALUATED)):
        found = rx.findall(logs)
        if found:
            stats[key] = int(found[-1])
    status_map = {
        S.SOLVED_SATISFICING: PlanStatus.SOLVED,
        S.SOLVED_OPTIMALLY: PlanStatus.SOLVED,
        S.UNSOLVABLE_PROVEN: PlanStatus.UNSOLVABLE,
        S.UNSOLVABLE_INCOMPLETELY: PlanStatus.UNSOLVABLE,
        S.TIMEOUT: PlanStatus.TIMEOUT,
    }
    status = status_map.get(res.status, PlanStatus.ERROR)
    steps: tuple[tuple[str, ...], ...] = ()
    if status is PlanStatus.SOLVED and res.plan is not None:
        steps = tuple(
            (ai.action.name, *(str(p.object().name) for p in ai.actual_parameters))
            for ai in res.plan.actions
        )
    message = f"{name}: {res.status.name.lower()}"
    if status is not PlanStatus.SOLVED:
        message += f" ({logs.strip().splitlines()[-1] if logs.strip() else 'no log'})"
    return _Outcome(status, steps, search_s, message, stats)


def _choose(engine: str, mode: str, n_ground_actions: int) -> str:
    if engine != "auto":
        return engine
    return "inprocess" if n_ground_actions <= AUTO_MAX_GROUND_ACTIONS[mode] else "fast-downward"


def _optimal(engine: str, mode: str) -> bool:
    return mode == "optimal"  # both engines run an admissible A* (LM-cut) in optimal mode


# --- cube-world tasks ---------------------------------------------------------------------------


def plan_task(
    task: Task,
    mode: Mode | str = "satisficing",
    timeout: float | None = 10.0,
    engine: str = "auto",
) -> PlanResult:
    """Plan ``task`` (from ``task.start``, which may be an observed state) with a PDDL planner.

    Args:
        task: The task; re-planning passes the observed placement as ``start``.
        mode: ``"satisficing"`` (fast, usually short plans) or ``"optimal"`` (shortest plans).
        timeout: Wall-clock limit for the planner [s], or None.
        engine: ``"auto"``, ``"inprocess"`` or ``"fast-downward"`` (see the module docstring).

    Returns:
        A :class:`PlanResult`; ``actions`` holds the validated plan when ``status`` is SOLVED.
        A start that already satisfies the goal gives SOLVED with no actions.

    Raises:
        InputError: Unknown mode or engine, or a non-positive timeout.
    """
    check_args(mode, engine, timeout)
    t0 = time.perf_counter()
    deadline = None if timeout is None else t0 + timeout
    n_ground = len(task.cells) ** 2 * len(task.cubes)
    chosen = _choose(engine, mode, n_ground)
    if task.goal_satisfied(task.start):
        return PlanResult(
            PlanStatus.SOLVED,
            planner_s=time.perf_counter() - t0,
            search_s=0.0,
            engine=chosen,
            mode=mode,
            optimal=True,
            message="the start satisfies the goal",
            validated=True,
            validation=VALIDATION,
            cost=0,
        )
    if chosen == "inprocess":
        out = _plan_inprocess(task, mode, deadline)
    else:
        from dmptamp.symbolic.model import up_problem

        out = _run_fast_downward(up_problem(task), mode, timeout)
    actions: tuple[PickPlace, ...] = ()
    status, message = out.status, out.message
    if status is PlanStatus.SOLVED:
        try:
            actions = _steps_to_actions(task, out.steps)
            validate_plan(task, actions)
        except PlanValidationError as exc:
            status, message, actions = PlanStatus.INVALID_PLAN, f"{message}; {exc}", ()
    planner_s = time.perf_counter() - t0
    log.info(
        "planned %s with %s: %s, %d actions, %.4f s",
        task.name,
        chosen,
        status.value,
        len(actions),
        planner_s,
    )
    return PlanResult(
        status,
        actions=actions,
        steps=out.steps if status is PlanStatus.SOLVED else (),
        planner_s=planner_s,
        search_s=out.search_s,
        engine=chosen,
        mode=mode,
        optimal=status is PlanStatus.SOLVED and _optimal(chosen, mode),
        message=message,
        stats=out.stats,
        validated=status is PlanStatus.SOLVED,
        validation=VALIDATION if status is PlanStatus.SOLVED else "",
        cost=len(actions) if status is PlanStatus.SOLVED else None,
    )


def _steps_to_actions(task: Task, steps: tuple[tuple[str, ...], ...]) -> tuple[PickPlace, ...]:
    cubes = {k.lower(): k for k in task.cubes}
    actions = []
    for step in steps:
        if len(step) != 4 or step[0].lower() != "pickplace":
            raise PlanValidationError(f"not a cube-world action: {step}")
        src, dst = parse_cell_name(step[1]), parse_cell_name(step[2])
        cube = cubes.get(step[3].lower())
        if src is None or dst is None or cube is None:
            raise PlanValidationError(f"unknown object in action {step}")
        actions.append(PickPlace(cube, src, dst))
    return tuple(actions)
