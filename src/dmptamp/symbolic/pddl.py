"""The cube-world PDDL model of design.md §3: domain and problem text, object names, plan text.

The domain is the thesis's (one predicate ``on``, one action ``pickplace``, the constant ``air``)
with STRIPS typing added (``cell``, ``thing``, ``cube - thing``). Typing changes no plan: it only
keeps a planner from grounding actions that can never apply (a cell as the moved cube, ``air``
carried from an empty cell to another), which makes grounding about 3x faster. The untyped
domain of design.md §3 is :data:`UNTYPED_DOMAIN_PDDL`; ``dmptamp plan --domain/--problem``
solves problems in either form (and any other PDDL that Fast Downward's translator reads).

Cells are named ``cell-R-C`` (row R, column C, both from 0) for any grid size.
"""

from __future__ import annotations

import re
from typing import NamedTuple

from dmptamp.symbolic.task import Cell, PickPlace, Task

DOMAIN_NAME = "cube-world"
AIR = "air"

DOMAIN_PDDL = """\
; Cube world of Urbaniak (2021), design.md §3, with STRIPS typing.
(define (domain cube-world)
  (:requirements :strips :typing)
  (:types cell thing - object
          cube - thing)
  (:constants air - thing)
  (:predicates (on ?cell - cell ?thing - thing))
  (:action pickplace
    :parameters (?from - cell ?to - cell ?cube - cube)
    :precondition (and (on ?to air) (on ?from ?cube))
    :effect (and (on ?from air) (on ?to ?cube)
                 (not (on ?to air)) (not (on ?from ?cube)))))
"""

UNTYPED_DOMAIN_PDDL = """\
; Cube world of Urbaniak (2021), design.md §3, exactly as the thesis writes it (untyped).
(define (domain cube-world)
  (:requirements :strips)
  (:constants air)
  (:predicates (on ?cell ?thing))
  (:action pickplace
    :parameters (?from ?to ?cube)
    :precondition (and (on ?to air) (on ?from ?cube))
    :effect (and (on ?from air) (on ?to ?cube)
                 (not (on ?to air)) (not (on ?from ?cube)))))
"""

_CELL_NAME = re.compile(r"cell-(\d+)-(\d+)")
_PDDL_NAME = re.compile(r"[^A-Za-z0-9_-]+")


def cell_name(cell: Cell) -> str:
    """PDDL object name of ``cell``: ``cell-R-C``."""
    return f"cell-{cell[0]}-{cell[1]}"


def parse_cell_name(name: str) -> Cell | None:
    """The cell named ``cell-R-C`` (case-insensitive), or None for any other name."""
    m = _CELL_NAME.fullmatch(name.lower())
    return (int(m.group(1)), int(m.group(2))) if m else None


def pddl_name(text: str, default: str = "task") -> str:
    """``text`` made a valid PDDL name (runs of other characters become ``-``)."""
    name = _PDDL_NAME.sub("-", text).strip("-")
    if not name or not name[0].isalpha():
        name = f"{default}-{name}" if name else default
    return name


def problem_pddl(task: Task) -> str:
    """The PDDL problem of ``task`` in the typed cube-world domain.

    The initial state names the content of every cell (a cube or ``air``); the goal holds one
    ``(on cell cube)`` per goal entry and one ``(on cell air)`` per cell that must end empty.
    """
    occupant = {cell: cube for cube, cell in task.start.items()}
    cells = " ".join(cell_name(c) for c in task.cells)
    cubes = " ".join(task.cubes)
    init = "\n    ".join(f"(on {cell_name(c)} {occupant.get(c, AIR)})" for c in task.cells)
    goals = [f"(on {cell_name(cell)} {cube})" for cube, cell in task.goal.items()]
    goals += [f"(on {cell_name(cell)} {AIR})" for cell in task.empty_goal_cells]
    goal = "\n    ".join(goals)
    objects = f"{cells} - cell" + (f"\n    {cubes} - cube" if cubes else "")
    return (
        f"(define (problem {pddl_name(task.name)})\n"
        f"  (:domain {DOMAIN_NAME})\n"
        f"  (:objects\n    {objects})\n"
        f"  (:init\n    {init})\n"
        f"  (:goal (and\n    {goal})))\n"
    )


class ProblemFacts(NamedTuple):
    """A problem as pyperplan reads it: the typed objects and the domain's constants as
    ``(name, type)``, the initial facts and the goal facts, each fact as pyperplan writes it
    (``"(on cell-0-0 air)"``)."""

    objects: tuple[tuple[str, str], ...]
    init: tuple[str, ...]
    goal: tuple[str, ...]


def problem_facts(task: Task) -> ProblemFacts:
    """:func:`problem_pddl` as pyperplan reads it, without writing the text (the tests check it
    against the parsed text)."""
    occupant = {cell: cube for cube, cell in task.start.items()}
    objects = (
        *((cell_name(c), "cell") for c in task.cells),
        *((cube, "cube") for cube in task.cubes),
        (AIR, "thing"),
    )
    init = tuple(f"(on {cell_name(c)} {occupant.get(c, AIR)})" for c in task.cells)
    goal = tuple(f"(on {cell_name(cell)} {cube})" for cube, cell in task.goal.items())
    goal += tuple(f"(on {cell_name(cell)} {AIR})" for cell in task.empty_goal_cells)
    return ProblemFacts(objects, init, goal)


def action_pddl(action: PickPlace) -> str:
    """``(pickplace cell-R-C cell-R-C cube)`` for ``action``."""
    return f"(pickplace {cell_name(action.from_cell)} {cell_name(action.to_cell)} {action.cube})"


def plan_text(steps: tuple[tuple[str, ...], ...], cost: int | None = None) -> str:
    """A plan in the usual planner output form: one ``(action arg ...)`` per line, then the cost
    (``cost``, e.g. a ``total-cost``; None: the number of steps, unit cost)."""
    lines = [f"({' '.join(step)})" for step in steps]
    if cost is None or cost == len(steps):
        lines.append(f"; cost = {len(steps)} (unit cost)")
    else:
        lines.append(f"; cost = {cost} (general cost)")
    return "\n".join(lines) + "\n"
