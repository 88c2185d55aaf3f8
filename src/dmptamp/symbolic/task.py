"""Cube-world tasks and actions: the values every layer above the task planner shares.

Notation: a *cell* is ``(row, col)`` on an ``n_rows x n_cols`` grid (row 0 / col 0 at the grid's
lower-left corner seen from above; rows run along world X, columns along world Y; see
``dmptamp.sim``).
A *cube* is named by a PDDL-valid string (default ``cube1``..``cubeN``). A task maps each cube to
its start cell and (possibly only some) cubes to goal cells; a cube missing from ``goal`` may end
anywhere. ``empty_goal_cells`` are cells that must end empty (the thesis names every cell).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

Cell = tuple[int, int]


@dataclass(frozen=True)
class PickPlace:
    """One ``pickplace(from, to, cube)`` action of SPEC §3."""

    cube: str
    from_cell: Cell
    to_cell: Cell


@dataclass(frozen=True)
class Task:
    """A rearrangement task on a grid.

    Attributes:
        n_rows: Grid rows (along world X).
        n_cols: Grid columns (along world Y).
        start: Cube name -> start cell.
        goal: Cube name -> goal cell (partial goals allowed).
        empty_goal_cells: Cells that must be empty at the goal.
        name: A label for reports.
    """

    n_rows: int
    n_cols: int
    start: Mapping[str, Cell]
    goal: Mapping[str, Cell]
    empty_goal_cells: tuple[Cell, ...] = ()
    name: str = "task"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", MappingProxyType(dict(self.start)))
        object.__setattr__(self, "goal", MappingProxyType(dict(self.goal)))

    @property
    def cubes(self) -> tuple[str, ...]:
        """Cube names in start order."""
        return tuple(self.start)

    @property
    def cells(self) -> tuple[Cell, ...]:
        """Every cell, row-major."""
        return tuple((r, c) for r in range(self.n_rows) for c in range(self.n_cols))
