"""Reading cube-world problems written by others: objects named freely, partial goals.

A problem is read as a cube-world problem when its domain has the fluent ``on`` with two
parameters and the action ``pickplace`` with three. A *cell* is any object that is the first
argument of an ``on`` atom (in the initial state or the goal); a *cube* is any second argument
except the constant ``air``. Cells keep their PDDL names; when every cell is named ``cell-R-C``
the problem also converts to a :class:`~dmptamp.symbolic.task.Task` on the grid they span.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dmptamp.symbolic.pddl import AIR, parse_cell_name
from dmptamp.symbolic.task import Task, TaskError


@dataclass(frozen=True)
class CubeWorldProblem:
    """A cube-world problem by PDDL names.

    Attributes:
        name: The problem's name.
        cells: Cell names, in the order they first appear.
        cubes: Cube names, in the order they first appear.
        start: Cube -> cell name at the start (a cube without an ``on`` atom is absent).
        goal: Cube -> cell name required at the goal.
        empty_goal_cells: Cells that must end empty (``(on cell air)`` goals).
    """

    name: str
    cells: tuple[str, ...]
    cubes: tuple[str, ...]
    start: dict[str, str]
    goal: dict[str, str]
    empty_goal_cells: tuple[str, ...]

    def to_task(self) -> Task | None:
        """The task on the grid the ``cell-R-C`` names span, or None when the cells are named
        otherwise, do not fill a grid, or the placements are inconsistent."""
        cells = {name: parse_cell_name(name) for name in self.cells}
        if not cells or any(c is None for c in cells.values()):
            return None
        grid = [c for c in cells.values() if c is not None]
        n_rows = max(r for r, _ in grid) + 1
        n_cols = max(c for _, c in grid) + 1
        if len(set(grid)) != n_rows * n_cols:
            return None  # not a full grid: a Task would invent cells the problem lacks
        try:
            return Task(
                n_rows,
                n_cols,
                {k: cells[v] for k, v in self.start.items()},  # type: ignore[misc]
                {k: cells[v] for k, v in self.goal.items()},  # type: ignore[misc]
                empty_goal_cells=tuple(cells[c] for c in self.empty_goal_cells),  # type: ignore[misc]
                name=self.name,
            )
        except TaskError:
            return None


def _atoms(expr: Any) -> list[Any] | None:
    """The fluent atoms of a conjunction, or None if ``expr`` is not a plain conjunction."""
    if expr.is_fluent_exp():
        return [expr]
    if expr.is_and():
        out: list[Any] = []
        for arg in expr.args:
            sub = _atoms(arg)
            if sub is None:
                return None
            out += sub
        return out
    return None


def cube_world_view(problem: Any) -> CubeWorldProblem | None:
    """Read a unified-planning problem as a cube-world problem, or None if it is not one."""
    fluents = {f.name.lower(): f for f in problem.fluents}
    actions = {a.name.lower(): a for a in problem.actions}
    on = fluents.get("on")
    act = actions.get("pickplace")
    if on is None or act is None or on.arity != 2 or len(act.parameters) != 3:
        return None
    cells: dict[str, None] = {}
    cubes: dict[str, None] = {}
    start: dict[str, str] = {}

    def note(cell: str, thing: str) -> None:
        cells.setdefault(cell)
        if thing.lower() != AIR:
            cubes.setdefault(thing)

    for fluent, value in problem.initial_values.items():
        if fluent.fluent().name.lower() != "on" or not value.bool_constant_value():
            continue
        cell, thing = (a.object().name for a in fluent.args)
        note(cell, thing)
        if thing.lower() != AIR:
            start[thing] = cell
    goal: dict[str, str] = {}
    empty: list[str] = []
    for g in problem.goals:
        atoms = _atoms(g)
        if atoms is None:
            return None  # goals beyond conjunctions of atoms: not read as a cube world
        for atom in atoms:
            if atom.fluent().name.lower() != "on":
                return None
            cell, thing = (a.object().name for a in atom.args)
            note(cell, thing)
            if thing.lower() == AIR:
                empty.append(cell)
            else:
                goal[thing] = cell
    return CubeWorldProblem(
        problem.name, tuple(cells), tuple(cubes), start, goal, tuple(dict.fromkeys(empty))
    )
