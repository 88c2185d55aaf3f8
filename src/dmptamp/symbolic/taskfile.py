"""Task files: a cube-world task (and optional scene sizes) in TOML, for users.

Format (every key but ``grid.rows``, ``grid.cols``, ``start`` and ``goal`` is optional)::

    name = "swap-two"          # a label for reports
    seed = 7                   # seeds the scene noise of runs of this task

    [grid]
    rows = 3                   # along world X
    cols = 3                   # along world Y
    pitch_x = 0.10             # cell pitch along X [m]
    pitch_y = 0.15             # cell pitch along Y [m]

    [cubes]
    names = ["cube1", "cube2"] # the cubes; default: those named in [start]
    size = 0.04                # footprint edge L̂ [m]
    height = 0.04              # height Ĥ [m]

    [start]                    # "row,col" = cube: where each cube starts (unnamed cells are empty)
    "0,0" = "cube1"
    "0,1" = "cube2"

    [goal]                     # "row,col" = cube, or "" for a cell that must end empty
    "0,0" = "cube2"
    "0,1" = "cube1"

A cube missing from ``[goal]`` may end anywhere. Every defect raises :class:`TaskFileError`
naming the file, the key and (where it can be found) the line.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dmptamp.symbolic.task import CUBE_NAME, Cell, Task, TaskError

TOP_KEYS = ("name", "seed", "grid", "cubes", "start", "goal")
GRID_KEYS = ("rows", "cols", "pitch_x", "pitch_y")
CUBE_KEYS = ("names", "size", "height")
_CELL_KEY = re.compile(r"\s*(-?\d+)\s*,\s*(-?\d+)\s*")


class TaskFileError(TaskError):
    """A task file is missing, not TOML, or describes an inconsistent task."""


@dataclass(frozen=True)
class TaskFile:
    """A loaded task file.

    Attributes:
        task: The task.
        pitch_x: Cell pitch along world X [m], None when absent.
        pitch_y: Cell pitch along world Y [m], None when absent.
        cube_size: Cube footprint edge L̂ [m], None when absent.
        cube_height: Cube height Ĥ [m], None when absent.
        seed: Seed for the scene of runs of this task, None when absent.
        path: The file it came from.
    """

    task: Task
    pitch_x: float | None = None
    pitch_y: float | None = None
    cube_size: float | None = None
    cube_height: float | None = None
    seed: int | None = None
    path: Path | None = None


class _Reader:
    """Checks one parsed file, with messages that name the key and its line."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.splitlines()

    def line_of(self, section: str | None, key: str | None = None) -> int | None:
        """Line number (from 1) of ``key`` in ``[section]`` (or of the header), if found."""
        current: str | None = None
        for i, raw in enumerate(self.lines, start=1):
            line = raw.split("#", 1)[0].strip()
            header = re.fullmatch(r"\[\s*([^\]]+?)\s*\]", line)
            if header:
                current = header.group(1).strip().strip("\"'")
                if key is None and current == section:
                    return i
                continue
            if key is not None and current == section:
                lhs = line.split("=", 1)[0].strip().strip("\"'") if "=" in line else None
                if lhs == key:
                    return i
        return None

    def error(self, section: str | None, key: str | None, message: str) -> TaskFileError:
        where = ".".join(p for p in (section, f'"{key}"' if key and "," in key else key) if p)
        line = self.line_of(section, key)
        at = f" (line {line})" if line else ""
        return TaskFileError(f"{self.path}: {where or 'file'}{at}: {message}")

    def table(self, data: dict[str, Any], key: str, required: bool = True) -> dict[str, Any]:
        if key not in data:
            if required:
                raise self.error(None, None, f"missing table [{key}]")
            return {}
        value = data[key]
        if not isinstance(value, dict):
            raise self.error(None, key, f"expected a table [{key}], got {value!r}")
        return value

    def unknown_keys(
        self, section: str | None, data: dict[str, Any], valid: tuple[str, ...]
    ) -> None:
        for key in data:
            if key not in valid:
                raise self.error(section, key, f"unknown key; valid keys: {', '.join(valid)}")

    def positive_int(self, section: str, data: dict[str, Any], key: str) -> int:
        if key not in data:
            raise self.error(section, None, f"missing key {key!r}")
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise self.error(section, key, f"expected a positive integer, got {v!r}")
        return v

    def positive_float(self, section: str, data: dict[str, Any], key: str) -> float | None:
        if key not in data:
            return None
        v = data[key]
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float))
            or not (math.isfinite(v) and v > 0)
        ):
            raise self.error(section, key, f"expected a positive length in metres, got {v!r}")
        return float(v)

    def cell(self, section: str, key: str, n_rows: int, n_cols: int) -> Cell:
        m = _CELL_KEY.fullmatch(key)
        if not m:
            raise self.error(section, key, 'unknown cell: a cell is written "row,col", e.g. "0,2"')
        cell = (int(m.group(1)), int(m.group(2)))
        if not (0 <= cell[0] < n_rows and 0 <= cell[1] < n_cols):
            raise self.error(
                section,
                key,
                f"unknown cell {cell}: the grid is {n_rows}x{n_cols} "
                f"(rows 0..{n_rows - 1}, cols 0..{n_cols - 1})",
            )
        return cell

    def placement(
        self, section: str, data: dict[str, Any], n_rows: int, n_cols: int, cubes: list[str] | None
    ) -> tuple[dict[str, Cell], list[Cell]]:
        """Read ``[section]``: cube -> cell, and the cells marked empty ("")."""
        placed: dict[str, Cell] = {}
        key_of_cube: dict[str, str] = {}
        key_of_cell: dict[Cell, str] = {}
        empty: list[Cell] = []
        for key, value in data.items():
            cell = self.cell(section, key, n_rows, n_cols)
            if cell in key_of_cell:
                raise self.error(
                    section, key, f'cell {cell} is given twice (also as "{key_of_cell[cell]}")'
                )
            key_of_cell[cell] = key
            if isinstance(value, list):
                raise self.error(
                    section, key, f"two cubes in one cell: {value!r}; a cell holds one cube"
                )
            if not isinstance(value, str):
                raise self.error(section, key, f'expected a cube name or "", got {value!r}')
            if value == "":
                empty.append(cell)
                continue
            if not CUBE_NAME.fullmatch(value):
                raise self.error(section, key, f"{value!r} is not a valid cube name")
            if cubes is not None and value not in cubes:
                raise self.error(section, key, f"unknown cube {value!r}; cubes: {', '.join(cubes)}")
            if value in placed:
                raise self.error(
                    section,
                    key,
                    f'cube {value} is in two cells: "{key_of_cube[value]}" and "{key}"',
                )
            placed[value] = cell
            key_of_cube[value] = key
        return placed, empty


def load_task_file(path: str | os.PathLike[str]) -> TaskFile:
    """Read and check a task file (format in the module docstring).

    Raises:
        TaskFileError: The file is missing, not valid TOML, has unknown keys, or describes an
            inconsistent task (a cube in two cells, an unknown cube or cell, more cubes than
            cells, a goal that leaves a cube nowhere, two cubes in one goal cell).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TaskFileError(f"{path}: task file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TaskFileError(f"{path}: cannot read the task file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TaskFileError(f"{path}: not valid TOML: {exc}") from None
    rd = _Reader(path, text)
    rd.unknown_keys(None, data, TOP_KEYS)

    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise rd.error(None, "name", f"expected a non-empty string, got {name!r}")
    seed = data.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise rd.error(None, "seed", f"expected a non-negative integer, got {seed!r}")

    grid = rd.table(data, "grid")
    rd.unknown_keys("grid", grid, GRID_KEYS)
    n_rows = rd.positive_int("grid", grid, "rows")
    n_cols = rd.positive_int("grid", grid, "cols")
    pitch_x = rd.positive_float("grid", grid, "pitch_x")
    pitch_y = rd.positive_float("grid", grid, "pitch_y")

    cubes_t = rd.table(data, "cubes", required=False)
    rd.unknown_keys("cubes", cubes_t, CUBE_KEYS)
    cube_size = rd.positive_float("cubes", cubes_t, "size")
    cube_height = rd.positive_float("cubes", cubes_t, "height")
    names: list[str] | None = None
    if "names" in cubes_t:
        raw = cubes_t["names"]
        if not isinstance(raw, list) or not all(isinstance(n, str) for n in raw):
            raise rd.error("cubes", "names", f"expected a list of cube names, got {raw!r}")
        names = list(raw)
        for n in names:
            if not CUBE_NAME.fullmatch(n):
                raise rd.error("cubes", "names", f"{n!r} is not a valid cube name")
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise rd.error("cubes", "names", f"cube(s) named twice: {', '.join(dup)}")
        if len(names) > n_rows * n_cols:
            raise rd.error(
                "cubes",
                "names",
                f"more cubes than cells: {len(names)} cubes, {n_rows * n_cols} cells",
            )

    start, _ = rd.placement("start", rd.table(data, "start"), n_rows, n_cols, names)
    if names is not None:
        missing = [n for n in names if n not in start]
        if missing:
            raise rd.error("start", None, f"no start cell for cube(s) {', '.join(missing)}")
        start = {n: start[n] for n in names}
    cubes = list(start)
    goal, empty = rd.placement("goal", rd.table(data, "goal"), n_rows, n_cols, cubes)
    n_may_hold = n_rows * n_cols - len(empty)
    if n_may_hold < len(cubes):
        raise rd.error(
            "goal",
            None,
            f"the goal leaves a cube nowhere: {len(cubes)} cubes but only {n_may_hold} cells "
            f"may hold one ({len(empty)} must end empty)",
        )
    try:
        task = Task(n_rows, n_cols, start, goal, empty_goal_cells=tuple(empty), name=name)
    except TaskError as exc:
        raise TaskFileError(f"{path}: {exc}") from None
    return TaskFile(task, pitch_x, pitch_y, cube_size, cube_height, seed, path)


def task_file_text(task: Task, seed: int | None = None) -> str:
    """The task-file (TOML) text of ``task``, readable by :func:`load_task_file`."""
    import json  # TOML basic strings are JSON strings for the names used here

    lines = [f"name = {json.dumps(task.name)}"]
    if seed is not None:
        lines.append(f"seed = {seed}")
    lines += ["", "[grid]", f"rows = {task.n_rows}", f"cols = {task.n_cols}", "", "[cubes]"]
    lines.append(f"names = [{', '.join(json.dumps(k) for k in task.cubes)}]")
    lines += ["", "[start]"]
    lines += [f'"{r},{c}" = {json.dumps(k)}' for k, (r, c) in task.start.items()]
    lines += ["", "[goal]"]
    lines += [f'"{r},{c}" = {json.dumps(k)}' for k, (r, c) in task.goal.items()]
    lines += [f'"{r},{c}" = ""' for r, c in task.empty_goal_cells]
    return "\n".join(lines) + "\n"
