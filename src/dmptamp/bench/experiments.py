"""The thesis's experiments (design.md §9): standard and generalisation, 20 seeded tasks each.

* ``standard`` (Urbaniak 2021, Fig. 3.8): 8 cubes of 0.04 m on the 3 × 3 grid, random start and
  goal permutations (:func:`dmptamp.symbolic.random_task`).
* ``generalize`` (Table 3.4, Fig. 3.9): the same policy, no retraining; per task a block size
  L̂ × L̂ × Ĥ (same for all cubes) and a position noise e_v per cell:
  Ĥ ~ U[0.8, 2.8]·h_cube, L̂ ~ U[0.6, 1.2]·h_cube, each component of e_v ~ U[−b, b] with
  b = v_X/2 − L̂ − 0.001 (so a cube never leaves its half-pitch).

Task i of a run with seed s draws everything from ``numpy.random.default_rng([s, i])``: first the
task, then (generalize) the variation, then the solver's own draws. The two experiments with the
same seed therefore share their start/goal permutations.

Results are plain data (``ExperimentResult.to_dict()`` is ``results.json``): a ``summary`` (see
:func:`summarise`) and one record per task with its plan and per-action records.
"""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dmptamp.bench.faults import FaultRecord, account, fault_summary
from dmptamp.errors import BenchError, InputError, Registry
from dmptamp.sim.faults import FaultConfig, FaultyWorld
from dmptamp.stats import stats
from dmptamp.symbolic.task import Cell, Task
from dmptamp.tamp.interface import TampSolver
from dmptamp.tamp.records import FORMAT_VERSION, SolveResult

if TYPE_CHECKING:
    from dmptamp.sim import SceneConfig, World

log = logging.getLogger(__name__)

H_CUBE = 0.04  # design.md §2: standard cube edge [m]
PITCH_X = 0.10  # design.md §2: cell pitch along X [m]
PITCH_Y = 0.15  # design.md §2: cell pitch along Y [m]
HEIGHT_RANGE = (0.8, 2.8)  # design.md §9 / thesis Table 3.4: Ĥ / h_cube
SIZE_RANGE = (0.6, 1.2)  # design.md §9 / thesis Table 3.4: L̂ / h_cube
NOISE_MARGIN = 0.001  # design.md §9: e_v ∈ ±(v_X/2 − L̂ − 0.001)


class ExperimentError(BenchError, InputError):
    """Invalid experiment settings (unknown experiment, no tasks)."""


@dataclass(frozen=True)
class Variation:
    """The scene of one task: block size, height and per-cell noise.

    Attributes:
        cube_size: L̂, the footprint side [m].
        cube_height: Ĥ [m].
        cell_offsets: e_v per cell, shape (n_rows, n_cols, 2) [m], or None for none.
        pitch_x: Cell pitch along X [m].
        pitch_y: Cell pitch along Y [m].
        cube_heights: Cube name -> its own height [m] where cubes differ (the ``mixed``
            experiment); the others have ``cube_height``.
    """

    cube_size: float = H_CUBE
    cube_height: float = H_CUBE
    cell_offsets: np.ndarray | None = None
    pitch_x: float = PITCH_X
    pitch_y: float = PITCH_Y
    cube_heights: tuple[tuple[str, float], ...] = ()

    def scene(self, n_rows: int, n_cols: int, cube_cells: Mapping[str, Cell]) -> SceneConfig:
        """The simulator scene with the cubes in ``cube_cells`` (``dmptamp.sim.SceneConfig``)."""
        from dmptamp.sim import SceneConfig

        return SceneConfig.from_cells(
            n_rows,
            n_cols,
            dict(cube_cells),
            cube_size=self.cube_size,
            cube_height=self.cube_height,
            pitch_x=self.pitch_x,
            pitch_y=self.pitch_y,
            cell_offsets=self.cell_offsets,
            cube_heights=dict(self.cube_heights),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain data for results.json."""
        return {
            "cube_size": self.cube_size,
            "cube_height": self.cube_height,
            "cell_offsets": None if self.cell_offsets is None else self.cell_offsets.tolist(),
            "pitch_x": self.pitch_x,
            "pitch_y": self.pitch_y,
            "cube_heights": dict(self.cube_heights),
        }


def draw_variation(
    rng: np.random.Generator,
    n_rows: int = 3,
    n_cols: int = 3,
    *,
    h_cube: float = H_CUBE,
    pitch_x: float = PITCH_X,
    pitch_y: float = PITCH_Y,
) -> Variation:
    """Draw one generalisation scene (design.md §9, thesis Table 3.4).

    Args:
        rng: Random generator.
        n_rows: Grid rows.
        n_cols: Grid columns.
        h_cube: Standard cube edge [m].
        pitch_x: Cell pitch along X [m] (v_X).
        pitch_y: Cell pitch along Y [m].

    Returns:
        A :class:`Variation` with Ĥ, L̂ and e_v of shape (n_rows, n_cols, 2).
    """
    height = float(rng.uniform(*HEIGHT_RANGE)) * h_cube
    size = float(rng.uniform(*SIZE_RANGE)) * h_cube
    bound = pitch_x / 2.0 - size - NOISE_MARGIN
    if bound < 0:
        raise ExperimentError(f"cube side {size:.4f} m leaves no room for noise at pitch {pitch_x}")
    offsets = rng.uniform(-bound, bound, size=(n_rows, n_cols, 2))
    return Variation(size, height, offsets, pitch_x, pitch_y)


@dataclass(frozen=True)
class TaskSpec:
    """One task of an experiment with its scene and its seed."""

    task: Task
    variation: Variation
    seed: tuple[int, ...]


def _standard(rng: np.random.Generator, i: int) -> tuple[Task, Variation]:
    from dmptamp.symbolic import random_task

    return random_task(rng, name=f"task{i:02d}"), Variation()


def _generalize(rng: np.random.Generator, i: int) -> tuple[Task, Variation]:
    from dmptamp.symbolic import random_task

    task = random_task(rng, name=f"task{i:02d}")
    return task, draw_variation(rng, task.n_rows, task.n_cols)


#: The ``mixed`` experiment's grid: 4 x 4 cells at the standard pitch, 13 cubes (3 cells free).
MIXED_GRID = (4, 4, 13)


def _mixed(rng: np.random.Generator, i: int) -> tuple[Task, Variation]:
    """dmptamp's harder experiment: cubes of different heights within one task, over the
    thesis's range Ĥ ∈ [0.8, 2.8] h_cube (0.032–0.112 m), each drawn on its own, so that a
    movement's tallest obstacle differs from its neighbours' and from the cube it carries; on a
    4 x 4 grid with 13 cubes, tall cubes stand beside the start and goal cells of most moves."""
    from dmptamp.symbolic import random_task

    n_rows, n_cols, n_cubes = MIXED_GRID
    task = random_task(rng, n_rows, n_cols, n_cubes, name=f"task{i:02d}")
    heights = rng.uniform(*HEIGHT_RANGE, size=len(task.cubes)) * H_CUBE
    return task, Variation(cube_heights=tuple(zip(task.cubes, heights.tolist(), strict=True)))


#: Experiment name -> task generator ``(rng, index) -> (Task, Variation)``.
EXPERIMENTS = Registry("experiment")
EXPERIMENTS["standard"] = _standard
EXPERIMENTS["generalize"] = _generalize
EXPERIMENTS["mixed"] = _mixed


def make_tasks(
    experiment: str, n_tasks: int, seed: int
) -> list[tuple[TaskSpec, np.random.Generator]]:
    """The seeded tasks of an experiment, each with the generator its solver continues from."""
    gen = EXPERIMENTS.lookup(experiment)
    if n_tasks < 1:
        raise ExperimentError(f"--tasks must be >= 1, got {n_tasks}")
    out = []
    for i in range(n_tasks):
        rng = np.random.default_rng([seed, i])
        task, variation = gen(rng, i)  # type: ignore[operator]
        out.append((TaskSpec(task, variation, (seed, i)), rng))
    return out


def scene_config(spec: TaskSpec) -> SceneConfig:
    """The simulator scene of a task in its start state."""
    return spec.variation.scene(spec.task.n_rows, spec.task.n_cols, spec.task.start)


@dataclass(frozen=True)
class TaskRecord:
    """One solved task of an experiment: its spec, the solver's result, the wall time.

    Attributes:
        spec: The task, its scene and its seed.
        result: What the solver returned.
        wall_s: Wall-clock seconds of the whole solve, simulation included.
        faults: The faults injected into the task's world and what became of them.
        goal_reached: Whether the world's real final state (without observation noise)
            satisfies the goal; None when no faults were injected (then it is the result's own
            verdict).
    """

    spec: TaskSpec
    result: SolveResult
    wall_s: float
    faults: tuple[FaultRecord, ...] = ()
    goal_reached: bool | None = None

    @property
    def name(self) -> str:
        """The task's name."""
        return self.spec.task.name

    def to_dict(self) -> dict[str, Any]:
        """The task's entry of results.json."""
        t = self.result.timing
        task = self.spec.task
        return {
            "name": task.name,
            "seed": list(self.spec.seed),
            "status": self.result.status.value,
            "message": self.result.message,
            "start": {k: list(v) for k, v in task.start.items()},
            "goal": {k: list(v) for k, v in task.goal.items()},
            "scene": self.spec.variation.to_dict(),
            "plan": [[a.cube, list(a.from_cell), list(a.to_cell)] for a in self.result.plan],
            "plan_length": len(self.result.plan),
            "task_planning_s": t.task_s,
            "search_s": t.search_s,
            "online_compute_s": t.online_s,
            "motion_s": t.motion_s,
            "integration_s": t.integration_s,
            "execution_s": t.execution_s,
            "timing_s": t.timing_s,
            "robot_time_s": self.result.robot_time_s,
            "tcp_path_length_m": self.result.tcp_path_length_m,
            "wall_s": self.wall_s,
            "counters": dict(self.result.counters),
            "notes": list(self.result.notes),
            "events": [e.to_dict() for e in self.result.events],
            "faults": [f.to_dict() for f in self.faults],
            "goal_reached": self.goal_reached,
            "actions": [a.to_dict() for a in self.result.actions],
        }


def summarise(tasks: Iterable[TaskRecord], rc_decimals: int = 2) -> dict[str, Any]:
    """The summary of an experiment from its task records.

    Movements are counted from the attempt that completed each action (the first attempt when
    every action succeeds at once). Distinct inputs count (r_c rounded to ``rc_decimals``, r_L)
    pairs over every pick and place; the thesis does not say how it rounded, 2 decimals is the
    precision it quotes (e.g. r_c ≈ 0.68). Online compute is task planning plus every online
    stage (:mod:`dmptamp.tamp.records`).
    """
    tasks = list(tasks)
    actions = [a for t in tasks for a in t.result.actions]
    moves = [m for t in tasks for m in t.result.movements()]

    def key(inputs: tuple[float, float]) -> tuple[float, float]:
        return (round(float(inputs[0]), rc_decimals), round(float(inputs[1]), 1))

    shaped = [m for m in moves if m.inputs is not None]
    obstacle = [m for m in shaped if m.kind == "place_obstacle"]
    rcs = [float(m.inputs[0]) for m in shaped if m.inputs is not None]
    results = [t.result for t in tasks]
    return {
        "tasks": len(tasks),
        "tasks_succeeded": sum(r.ok for r in results),
        "actions": len(actions),
        "first_attempt_success": sum(a.first_attempt_success for a in actions),
        "succeeded": sum(a.ok for a in actions),
        "pick": sum(m.kind == "pick" for m in moves),
        "place_obstacle": sum(m.kind == "place_obstacle" for m in moves),
        "place_free": sum(m.kind == "place_free" for m in moves),
        "straight_moves": sum(m.inputs is None for m in moves),
        "distinct_inputs": len({key(m.inputs) for m in shaped if m.inputs is not None}),
        "distinct_place_obstacle_inputs": len(
            {key(m.inputs) for m in obstacle if m.inputs is not None}
        ),
        "rc_min": min(rcs) if rcs else None,
        "rc_max": max(rcs) if rcs else None,
        "shape_fallbacks": sum(a.shape_fallbacks for a in actions),
        "retries": sum(int(r.counters.get("retries", 0)) for r in results),
        "replans": sum(int(r.counters.get("replans", 0)) for r in results),
        "online_compute_s": stats(r.timing.online_s for r in results).to_dict(),
        "online_compute_per_action_s": stats(a.online_s for a in actions).to_dict(),
        "task_planning_s": stats(r.timing.task_s for r in results).to_dict(),
        "search_s": stats(
            r.timing.search_s for r in results if r.timing.search_s is not None
        ).to_dict(),
        "execution_s": stats(r.timing.execution_s for r in results).to_dict(),
        "plan_lengths": sorted(len(r.plan) for r in results),
        **path_quality(results),
        "faults": fault_summary(
            (f for t in tasks for f in t.faults),
            sum(t.result.ok and t.goal_reached is False for t in tasks),
        ),
    }


def path_quality(results: Iterable[SolveResult]) -> dict[str, dict[str, float | None]]:
    """Robot time and TCP path length per task, and per movement the peak height, the smallest
    clearance and the squared jerk, each as ``{median, max, min}`` (design.md §11, rule 10)."""
    results = list(results)
    ran = [m.quality for r in results for m in r.executed() if m.quality is not None]
    return {
        "robot_time_s": stats(r.robot_time_s for r in results).to_dict(),
        "tcp_path_length_m": stats(r.tcp_path_length_m for r in results).to_dict(),
        "peak_height_m": stats(q.peak_height_m for q in ran).to_dict(),
        "min_clearance_m": stats(q.min_clearance_m for q in ran).to_dict(),
        "squared_jerk": stats(q.squared_jerk for q in ran).to_dict(),
    }


@dataclass(frozen=True)
class ExperimentResult:
    """An experiment's results: settings, the summary and one record per task."""

    experiment: str
    seed: int
    solver: str
    tasks: tuple[TaskRecord, ...]
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def summary(self) -> dict[str, Any]:
        """See :func:`summarise`."""
        return summarise(self.tasks)

    def to_dict(self) -> dict[str, Any]:
        """``results.json``."""
        return {
            "format_version": FORMAT_VERSION,
            "experiment": self.experiment,
            "seed": self.seed,
            "solver": self.solver,
            "settings": self.settings,
            "summary": self.summary,
            "tasks": [t.to_dict() for t in self.tasks],
        }


def run_specs(
    experiment: str,
    specs: Sequence[tuple[TaskSpec, np.random.Generator]],
    solver: TampSolver,
    *,
    seed: int = 0,
    video_path: str | Path | None = None,
    progress: Callable[[int, TaskRecord], None] | None = None,
    settings: dict[str, Any] | None = None,
    video_fps: int = 5,
    warm_up: bool = True,
    faults: FaultConfig | None = None,
) -> ExperimentResult:
    """Build each task's world, solve it and collect the records.

    The first task is solved once beforehand in a world of its own and not recorded (cold
    start: lazy imports, the first planner call, compiling or loading the numba kernels); its
    wall time is recorded as ``cold_start_s`` in the settings.

    Args:
        experiment: Name for the report.
        specs: Tasks with their generators (:func:`make_tasks`).
        solver: Any :class:`~dmptamp.tamp.interface.TampSolver`.
        seed: Recorded in the results.
        video_path: When given, the first task is recorded to this MP4 file.
        progress: Called after each task with its index and record.
        settings: Extra settings recorded in the results.
        video_fps: Frames per simulated second of the video (offscreen rendering is software
            rendering here, ~0.1-1 s per frame, so the default is low).
        warm_up: Solve the first task once before the recorded runs.
        faults: Faults to inject into every recorded task's world (:mod:`dmptamp.sim.faults`),
            seeded per task from ``faults.seed`` and the task's seed.
    """
    settings = dict(settings or {})
    if warm_up and specs:
        settings["cold_start_s"] = warm_up_solver(solver, *specs[0])
    if faults is not None:
        settings["faults"] = faults.to_dict()
    records = []
    for i, (spec, rng) in enumerate(specs):
        video = video_path if i == 0 else None
        record = solve_task(experiment, spec, rng, solver, faults, video, video_fps)
        records.append(record)
        if progress is not None:
            progress(i, record)
    return ExperimentResult(experiment, seed, solver.name, tuple(records), settings)


def warm_up_solver(solver: TampSolver, spec: TaskSpec, rng: np.random.Generator) -> float:
    """Solve ``spec`` once in a world of its own, unrecorded (the cold start: lazy imports, the
    first planner call, compiling or loading the numba kernels); its wall seconds. ``rng`` is
    copied, so the recorded solve of the same task draws the same numbers."""
    from dmptamp.sim import World

    t0 = time.perf_counter()
    solver.solve(spec.task, World(scene_config(spec)), copy.deepcopy(rng))
    return time.perf_counter() - t0


def solve_task(
    experiment: str,
    spec: TaskSpec,
    rng: np.random.Generator,
    solver: TampSolver,
    faults: FaultConfig | None = None,
    video_path: str | Path | None = None,
    video_fps: int = 5,
) -> TaskRecord:
    """One recorded task of an experiment: build its world (:func:`make_world`), solve it, and
    with ``faults`` account for what was injected (the unit of work of :func:`run_specs` and of
    :mod:`dmptamp.bench.distributed`).

    Args:
        experiment: Name for the log.
        spec: The task.
        rng: The generator the solver continues from (:func:`make_tasks`).
        solver: The solver.
        faults: Faults to inject into the task's world.
        video_path: Record the solve to this MP4 file.
        video_fps: Frames per simulated second of the video.
    """
    world = make_world(spec, faults)
    t0 = time.perf_counter()
    if video_path is not None:
        with world.record(str(video_path), fps=video_fps):
            result = solver.solve(spec.task, world, rng)
    else:
        result = solver.solve(spec.task, world, rng)
    wall = time.perf_counter() - t0
    record = TaskRecord(spec, result, wall)
    if isinstance(world, FaultyWorld):
        reached = spec.task.goal_satisfied(world.true_observation().placement())
        record = replace(
            record, faults=account(world.events, result, reached), goal_reached=reached
        )
    log.info(
        "%s %s: %s, %d actions, online %.1f ms, planning %.1f ms",
        experiment,
        spec.task.name,
        result.status.value,
        len(result.plan),
        1e3 * result.timing.online_s,
        1e3 * result.timing.task_s,
    )
    return record


def make_world(spec: TaskSpec, faults: FaultConfig | None = None) -> World:
    """The world of a task in its start state; with ``faults`` a
    :class:`~dmptamp.sim.faults.FaultyWorld` seeded from ``faults.seed`` and the task's seed."""
    from dmptamp.sim import World

    config = scene_config(spec)
    if faults is None or not faults.kinds:
        return World(config)
    return FaultyWorld(config, faults, np.random.default_rng([faults.seed, *spec.seed]))


def run_experiment(
    experiment: str,
    solver: TampSolver,
    *,
    n_tasks: int = 20,
    seed: int = 0,
    video_path: str | Path | None = None,
    progress: Callable[[int, TaskRecord], None] | None = None,
    settings: dict[str, Any] | None = None,
) -> ExperimentResult:
    """Run design.md §9's ``standard`` or ``generalize`` experiment with ``solver``."""
    specs = make_tasks(experiment, n_tasks, seed)
    return run_specs(
        experiment,
        specs,
        solver,
        seed=seed,
        video_path=video_path,
        progress=progress,
        settings={"n_tasks": n_tasks, **(settings or {})},
    )


def task_file_spec(path: str | Path, seed: int = 0) -> tuple[TaskSpec, np.random.Generator]:
    """The task of a user task file (``dmptamp.symbolic.load_task_file``) with its scene."""
    from dmptamp.symbolic import load_task_file

    tf = load_task_file(path)
    variation = Variation(
        cube_size=tf.cube_size if tf.cube_size is not None else H_CUBE,
        cube_height=tf.cube_height if tf.cube_height is not None else H_CUBE,
        pitch_x=tf.pitch_x if tf.pitch_x is not None else PITCH_X,
        pitch_y=tf.pitch_y if tf.pitch_y is not None else PITCH_Y,
    )
    s = tf.seed if tf.seed is not None else seed
    return TaskSpec(tf.task, variation, (s, 0)), np.random.default_rng([s, 0])
