"""The ablation of shape sources (design.md §8.6): every source on the same tasks.

Each source (:data:`dmptamp.tamp.shapes.SHAPE_SOURCES`) runs the same seeded tasks with the same
encoder, fallback order, IK, checker, timing and simulator; only the DMP weights differ. A row
per source keeps what decides whether a shape earns its place: how many tasks and actions
succeed (at the first attempt, and with how many fallback shapes), and what the robot does
(robot time, TCP path length, peak height, clearance, squared jerk).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dmptamp.bench.compare_records import SystemSpec
from dmptamp.bench.experiments import (
    ExperimentResult,
    TaskRecord,
    make_tasks,
    run_specs,
    summarise,
)
from dmptamp.stats import Stats
from dmptamp.tamp.config import TampConfig
from dmptamp.tamp.interface import TampSolver
from dmptamp.tamp.records import FORMAT_VERSION

if TYPE_CHECKING:
    from dmptamp.bench.distributed import Cluster, Session

#: The path metrics of a row, in :func:`dmptamp.bench.experiments.path_quality`'s names.
PATH_METRICS = (
    "robot_time_s",
    "tcp_path_length_m",
    "peak_height_m",
    "min_clearance_m",
    "squared_jerk",
)


@dataclass(frozen=True)
class AblationRow:
    """One shape source's results on the ablation's tasks.

    Attributes:
        shapes: The source's name.
        tasks: Tasks run.
        tasks_succeeded: Tasks that reached their goal.
        actions: Actions of the executed plans.
        first_attempt_success: Actions that succeeded at their first attempt.
        shape_fallbacks: Movements that needed more than their first shape.
        own_shapes: The share of executed movements whose shape came from this source (below 1
            for ``qp`` when its QP had no solution or its shape failed and the policy's followed).
        online_compute_s: Online compute per task.
        metrics: Robot time and TCP path length per task; peak height, smallest clearance and
            squared jerk per movement (:data:`PATH_METRICS`).
    """

    shapes: str
    tasks: int
    tasks_succeeded: int
    actions: int
    first_attempt_success: int
    shape_fallbacks: int
    own_shapes: float | None
    online_compute_s: Stats
    metrics: dict[str, Stats] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """One entry of ``ablation.json``'s ``rows``."""
        return {
            "shapes": self.shapes,
            "tasks": self.tasks,
            "tasks_succeeded": self.tasks_succeeded,
            "actions": self.actions,
            "first_attempt_success": self.first_attempt_success,
            "shape_fallbacks": self.shape_fallbacks,
            "own_shapes": self.own_shapes,
            "online_compute_s": self.online_compute_s.to_dict(),
            **{k: self.metrics[k].to_dict() for k in PATH_METRICS},
        }


def ablation_row(shapes: str, tasks: Sequence[TaskRecord]) -> AblationRow:
    """The row of one source from its tasks' records (the counts and metrics of
    :func:`~dmptamp.bench.experiments.summarise`)."""
    summary = summarise(tasks)
    own = [
        m.shapes_tried[-1].source == shapes
        for t in tasks
        for m in t.result.executed()
        if m.shapes_tried
    ]
    return AblationRow(
        shapes=shapes,
        tasks=summary["tasks"],
        tasks_succeeded=summary["tasks_succeeded"],
        actions=summary["actions"],
        first_attempt_success=summary["first_attempt_success"],
        shape_fallbacks=summary["shape_fallbacks"],
        own_shapes=sum(own) / len(own) if own else None,
        online_compute_s=Stats(**summary["online_compute_s"]),
        metrics={k: Stats(**summary[k]) for k in PATH_METRICS},
    )


@dataclass(frozen=True)
class Ablation:
    """The ablation's rows and every source's full results.

    Attributes:
        experiment: The experiment the tasks come from.
        n_tasks: Tasks per source.
        seed: Seed of the task list.
        rows: One row per source, in the order run.
        results: Each source's experiment results (same order).
        settings: Recorded settings (configuration, policy).
    """

    experiment: str
    n_tasks: int
    seed: int
    rows: tuple[AblationRow, ...]
    results: tuple[ExperimentResult, ...]
    settings: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """``ablation.json`` (the rows; each source's results go to its own results.json)."""
        return {
            "format_version": FORMAT_VERSION,
            "experiment": self.experiment,
            "tasks": self.n_tasks,
            "seed": self.seed,
            "settings": self.settings,
            "rows": [r.to_dict() for r in self.rows],
        }


def run_ablation(
    experiment: str,
    n_tasks: int,
    seed: int,
    solvers: Sequence[tuple[str, TampSolver | SystemSpec]],
    *,
    settings: dict[str, Any] | None = None,
    progress: Callable[[str, int, TaskRecord], None] | None = None,
    cluster: Cluster | None = None,
) -> Ablation:
    """Run every source's solver on the same tasks (a fresh :func:`make_tasks` each: the same
    scenes and the same random draws).

    Args:
        experiment: ``standard``, ``generalize`` or ``mixed``.
        n_tasks: Tasks per source.
        seed: Seed of the task list.
        solvers: (source name, solver) pairs, e.g. ``DmpTampSolver(policy, shapes=source)``, or
            (source name, :class:`~dmptamp.bench.compare_records.SystemSpec`) pairs, from which
            the solver is built (:func:`dmptamp.bench.compare.build_solver`).
        settings: Recorded in the results.
        progress: Called after each task with the source, the task's index and its record.
        cluster: Solve the tasks as Ray tasks there, one Ray session for every source
            (:func:`dmptamp.bench.distributed.run_specs_distributed`; the solvers must then be
            specs); None: in this process.
    """
    if cluster is not None:
        from dmptamp.bench.distributed import ray_session

        with ray_session(cluster) as session:
            return _run(experiment, n_tasks, seed, solvers, settings, progress, session)
    return _run(experiment, n_tasks, seed, solvers, settings, progress, None)


def _run(
    experiment: str,
    n_tasks: int,
    seed: int,
    solvers: Sequence[tuple[str, TampSolver | SystemSpec]],
    settings: dict[str, Any] | None,
    progress: Callable[[str, int, TaskRecord], None] | None,
    session: Session | None,
) -> Ablation:
    rows, results = [], []
    for name, solver in solvers:

        def advance(i: int, record: TaskRecord, name: str = name) -> None:
            if progress is not None:
                progress(name, i, record)

        label = f"{experiment} ({name})"
        specs = make_tasks(experiment, n_tasks, seed)
        own = {**(settings or {}), "shapes": name, **_config_of(solver)}
        if session is not None:
            from dmptamp.bench.distributed import DistributedError, run_specs_distributed

            if not isinstance(solver, SystemSpec):
                raise DistributedError(f"a distributed ablation needs a SystemSpec for {name}")
            result = run_specs_distributed(
                label, specs, solver, session.cluster, seed=seed, progress=advance,
                settings=own, session=session,
            )  # fmt: skip
        else:
            if isinstance(solver, SystemSpec):
                from dmptamp.bench.compare import build_solver

                solver = build_solver(solver)
            result = run_specs(label, specs, solver, seed=seed, progress=advance, settings=own)
        rows.append(ablation_row(name, result.tasks))
        results.append(result)
    return Ablation(experiment, n_tasks, seed, tuple(rows), tuple(results), dict(settings or {}))


def _config_of(solver: Any) -> dict[str, Any]:
    """``{"config": …}`` of a solver with a ``config`` (the source's own), else nothing."""
    from dmptamp.config import to_dict

    config = solver.tamp if isinstance(solver, SystemSpec) else getattr(solver, "config", None)
    return {} if config is None else {"config": to_dict(config)}


def ablation_config(config: TampConfig, shapes: str) -> TampConfig:
    """``config`` with ``executive.shapes`` set to ``shapes``."""
    from dataclasses import replace

    return replace(config, executive=replace(config.executive, shapes=shapes))


def write_ablation(ablation: Ablation, directory: str | Path) -> None:
    """``ablation.json``, ``ablation.png`` and ``<source>/results.json`` into ``directory``
    (call inside :func:`dmptamp.io.atomic_directory`)."""
    from dmptamp.io import write_json
    from dmptamp.report.plots import plot_ablation

    directory = Path(directory)
    data = ablation.to_dict()
    write_json(directory / "ablation.json", data)
    for row, result in zip(ablation.rows, ablation.results, strict=True):
        (directory / row.shapes).mkdir()
        write_json(directory / row.shapes / "results.json", result.to_dict())
    plot_ablation(data, directory / "ablation.png")
