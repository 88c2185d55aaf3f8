"""The cube-world model as a unified-planning ``Problem`` (built directly, without parsing).

Building the problem in code takes about 0.5 ms where parsing its PDDL text with
unified-planning's reader takes about 0.1 s, which matters for the Fast Downward engine and for
plan validation with unified-planning's ``PlanValidator``. The model is the one of
:mod:`dmptamp.symbolic.pddl` (same names, same typing); tests check that both agree.
"""

from __future__ import annotations

from typing import Any

from dmptamp.symbolic.pddl import AIR, DOMAIN_NAME, cell_name, pddl_name
from dmptamp.symbolic.task import Task


def silence_credits() -> None:
    """Stop unified-planning from printing engine credits to stdout."""
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None


def up_problem(task: Task) -> Any:
    """The unified-planning ``Problem`` of ``task`` in the typed cube-world domain.

    Returns:
        A ``unified_planning.model.Problem`` named after the task; objects are named as in
        :func:`dmptamp.symbolic.pddl.problem_pddl`.
    """
    import unified_planning.model as upm
    from unified_planning.shortcuts import BoolType, UserType

    cell_t = UserType("cell")
    thing_t = UserType("thing")
    cube_t = UserType("cube", thing_t)
    on = upm.Fluent("on", BoolType(), cell=cell_t, thing=thing_t)
    air = upm.Object(AIR, thing_t)
    act = upm.InstantaneousAction("pickplace", **{"from": cell_t, "to": cell_t, "cube": cube_t})
    src, dst, cube = act.parameters
    act.add_precondition(on(dst, air))
    act.add_precondition(on(src, cube))
    act.add_effect(on(src, air), True)
    act.add_effect(on(dst, cube), True)
    act.add_effect(on(dst, air), False)
    act.add_effect(on(src, cube), False)

    problem = upm.Problem(pddl_name(task.name))
    problem.add_fluent(on, default_initial_value=False)
    problem.add_action(act)
    cells = {c: upm.Object(cell_name(c), cell_t) for c in task.cells}
    cubes = {k: upm.Object(k, cube_t) for k in task.cubes}
    problem.add_objects([*cells.values(), *cubes.values(), air])
    occupant = {cell: k for k, cell in task.start.items()}
    for c, obj in cells.items():
        problem.set_initial_value(on(obj, cubes[occupant[c]] if c in occupant else air), True)
    for k, c in task.goal.items():
        problem.add_goal(on(cells[c], cubes[k]))
    for c in task.empty_goal_cells:
        problem.add_goal(on(cells[c], air))
    return problem


__all__ = ["DOMAIN_NAME", "silence_credits", "up_problem"]
