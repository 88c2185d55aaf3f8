"""Ray as the distributed engine of ``run``, ``compare`` and ``ablate`` (docs/distributed.md).

The work is split by task: an experiment's task (its seed and index) or a comparison's job is
one Ray task, solved by :func:`dmptamp.bench.experiments.solve_task` or
:func:`dmptamp.bench.compare.solve_one`, the same functions the serial runs call. Each worker
process builds its solver once from a picklable :class:`~dmptamp.bench.compare_records.SystemSpec`
(loading the policy once, by directory), warms it up on the unrecorded cold-start task before
its first recorded task, and builds a fresh world per task; a task's generator travels with it.
The results are therefore those of the serial run (plans, inputs, statuses, counts); only the
timings differ.

A worker that dies (its process or its node) loses no task: Ray resubmits the task to another
worker (``max_retries``); a task whose worker died on every allowed attempt is recorded with
status ``worker_lost`` and the reason, and the run goes on. An exception raised by the solver
itself is not retried and ends the run, as it does in the serial one.

Ray is an optional dependency (``pip install 'dmptamp[distributed]'``) imported only here and
only when a run is distributed; the serial path never imports it.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import socket
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dmptamp.bench.compare_records import ComparisonJob, ComparisonRecord, SystemSpec
from dmptamp.bench.experiments import ExperimentResult, TaskRecord, TaskSpec
from dmptamp.errors import BenchError, InputError
from dmptamp.stats import stats
from dmptamp.tamp.records import SolveResult, SolveStatus, SolveTiming

if TYPE_CHECKING:
    from dmptamp.sim.faults import FaultConfig
    from dmptamp.tamp.interface import TampSolver

#: How to install Ray with dmptamp.
INSTALL_HINT = "pip install 'dmptamp[distributed]'"
#: How often a task whose worker died is resubmitted before it counts as lost.
MAX_RETRIES = 3


class DistributedError(BenchError, InputError):
    """Invalid distributed settings (workers, address) or Ray is not installed."""


@dataclass(frozen=True)
class Cluster:
    """Where a distributed run's tasks go.

    Attributes:
        workers: Tasks solved at once. Without ``address``: the size of the local Ray started
            for the run. With it: at most this many tasks in flight on the cluster (None: as
            many as the cluster has CPUs).
        address: An existing Ray cluster's address (``HOST:6379``, or ``auto``), or None for a
            local Ray started and stopped by the run.
        max_retries: How often a task whose worker died is resubmitted.
    """

    workers: int | None = None
    address: str | None = None
    max_retries: int = MAX_RETRIES

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise DistributedError(f"--workers must be >= 1, got {self.workers}")
        if self.workers is None and not self.address:
            raise DistributedError("a distributed run needs --workers N or --address HOST:PORT")
        if self.max_retries < 0:
            raise DistributedError(f"max_retries must be >= 0, got {self.max_retries}")


def cluster_of(workers: int | None, address: str | None) -> Cluster | None:
    """The cluster of ``--workers`` and ``--address`` (None for neither: the serial run),
    checked, and Ray checked to be installed (without importing it)."""
    if workers is None and address is None:
        return None
    cluster = Cluster(workers, address)
    if importlib.util.find_spec("ray") is None:
        raise DistributedError(
            f"--workers/--address run on Ray, which is not installed; install it with "
            f"{INSTALL_HINT}"
        )
    return cluster


@dataclass(frozen=True)
class Session:
    """A connected Ray: how long it took to start or join, and how many tasks go at once."""

    cluster: Cluster
    start_s: float
    slots: int
    owned: bool

    def settings(self) -> dict[str, Any]:
        """What the results record of the engine (``settings["distributed"]``)."""
        return {
            "engine": "ray",
            "workers": self.slots,
            "address": self.cluster.address or "local",
            "ray_start_s": self.start_s,
            "max_retries": self.cluster.max_retries,
        }


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise DistributedError(f"Ray is not installed; install it with {INSTALL_HINT}") from None
    return ray


@contextmanager
def ray_session(cluster: Cluster) -> Iterator[Session]:
    """Start a local Ray of ``cluster.workers`` CPUs (no dashboard, worker logs not forwarded)
    or join the cluster at ``cluster.address``; shut it down afterwards. A Ray already
    initialised in this process is used as it is and left running."""
    ray = _ray()
    owned = not ray.is_initialized()
    t0 = time.perf_counter()
    if owned:
        if cluster.address:
            ray.init(address=cluster.address, log_to_driver=False, logging_level=logging.WARNING)
        else:
            ray.init(
                num_cpus=cluster.workers,
                include_dashboard=False,
                log_to_driver=False,
                logging_level=logging.WARNING,
                _node_ip_address="127.0.0.1",
                # Ray nices its workers (15) below the driver; the serial run is not niced
                _system_config={"worker_niceness": 0},
            )
    start_s = time.perf_counter() - t0
    slots = cluster.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    try:
        yield Session(cluster, start_s, slots, owned)
    finally:
        if owned:
            ray.shutdown()


def map_remote(
    session: Session,
    fn: Callable[..., Any],
    calls: Sequence[tuple[Any, ...]],
    done: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``fn(*call)`` for every call as Ray tasks, at most ``session.slots`` in flight; the
    results in the order of ``calls``. A call whose worker died on every attempt gives the
    :class:`ray.exceptions.RayError` that says why (an exception of ``fn`` itself is raised).

    Args:
        session: The connected Ray.
        fn: A module-level function (workers import it by name).
        calls: The arguments of each call.
        done: Called with each call's index and result as it arrives.
    """
    ray = _ray()
    remote = ray.remote(num_cpus=1, max_retries=session.cluster.max_retries)(fn)
    out: list[Any] = [None] * len(calls)
    pending: dict[Any, int] = {}
    todo = iter(range(len(calls)))

    def submit() -> None:
        i = next(todo, None)
        if i is not None:
            pending[remote.remote(*calls[i])] = i

    for _ in range(session.slots):
        submit()
    while pending:
        (ref,), _ = ray.wait(list(pending), num_returns=1)
        i = pending.pop(ref)
        try:
            out[i] = ray.get(ref)
        except ray.exceptions.RayTaskError:
            raise  # the solver's own error (also an instance of its class), as in a serial run
        except ray.exceptions.RayError as exc:  # worker or node lost on every attempt
            out[i] = exc
        submit()
        if done is not None:
            done(i, out[i])
    return out


def worker_lost(exc: BaseException, attempts: int) -> SolveResult:
    """The result of a task whose worker died on each of its ``attempts``."""
    reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return SolveResult(
        SolveStatus.WORKER_LOST,
        (),
        SolveTiming(0.0, 0.0, 0.0, 0.0),
        message=f"worker lost on {attempts} attempt(s): {type(exc).__name__}: {reason}",
    )


# ----------------------------------------------------------------------------- worker side
#: This process's experiment solvers, built and warmed up once: spec -> (solver, cold start s).
_SOLVERS: dict[SystemSpec, tuple[TampSolver, float | None]] = {}


def _worker() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


@dataclass(frozen=True)
class TaskOutcome:
    """What a worker returns for one experiment task.

    Attributes:
        record: The task's record.
        worker: ``host:pid`` of the process that solved it.
        cold_start_s: That process's warm-up seconds (None without a warm-up).
        video: The MP4 of the solve when one was asked for.
    """

    record: TaskRecord
    worker: str
    cold_start_s: float | None
    video: bytes | None = None


def experiment_task(
    experiment: str,
    system: SystemSpec,
    spec: TaskSpec,
    rng: np.random.Generator,
    faults: FaultConfig | None,
    warm: tuple[TaskSpec, np.random.Generator] | None,
    video_fps: int | None = None,
) -> TaskOutcome:
    """Solve one experiment task in this process (the Ray task of :func:`run_specs_distributed`).

    The solver is built from ``system`` on first use in the process and solves ``warm``
    unrecorded before its first recorded task, as :func:`~dmptamp.bench.experiments.run_specs`
    does once. With ``video_fps`` the solve is recorded and the MP4 returned by value.
    """
    from dmptamp.bench.compare import build_solver
    from dmptamp.bench.experiments import solve_task, warm_up_solver

    if system not in _SOLVERS:
        solver = build_solver(system)
        _SOLVERS[system] = (solver, warm_up_solver(solver, *warm) if warm else None)
    solver, cold = _SOLVERS[system]
    if video_fps is None:
        record = solve_task(experiment, spec, rng, solver, faults)
        return TaskOutcome(record, _worker(), cold)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "video.mp4"
        record = solve_task(experiment, spec, rng, solver, faults, path, video_fps)
        video = path.read_bytes() if path.exists() else None
    return TaskOutcome(record, _worker(), cold, video)


def comparison_job(job: ComparisonJob) -> tuple[ComparisonRecord, str, float]:
    """Solve one comparison job in this process (:func:`dmptamp.bench.compare.solve_one`);
    (record, ``host:pid``, this process's cold-start seconds of the job's system)."""
    from dmptamp.bench.compare import prepared_solver, solve_one

    record = solve_one(job)
    return record, _worker(), prepared_solver(job.system, job.root_seed)[1]


# ----------------------------------------------------------------------------- driver side
def _cold_start(by_worker: dict[str, float]) -> dict[str, Any]:
    return {"cold_start_s_workers": dict(sorted(by_worker.items()))} | {
        "cold_start_s": stats(by_worker.values()).median if by_worker else None
    }


def run_specs_distributed(
    experiment: str,
    specs: Sequence[tuple[TaskSpec, np.random.Generator]],
    system: SystemSpec,
    cluster: Cluster,
    *,
    seed: int = 0,
    video_path: str | Path | None = None,
    progress: Callable[[int, TaskRecord], None] | None = None,
    settings: dict[str, Any] | None = None,
    video_fps: int = 5,
    warm_up: bool = True,
    faults: FaultConfig | None = None,
    session: Session | None = None,
    task_fn: Callable[..., TaskOutcome] | None = None,
) -> ExperimentResult:
    """:func:`dmptamp.bench.experiments.run_specs` with one Ray task per task.

    Gives the serial run's :class:`~dmptamp.bench.experiments.ExperimentResult` (records in the
    order of ``specs``) but for the timings, and for a task lost with its worker on every
    attempt (status ``worker_lost``). The settings record the engine (``distributed``: workers,
    address, Ray's start-up seconds) and each worker's warm-up seconds (``cold_start_s`` is
    their median).

    Args:
        experiment: Name for the report.
        specs: Tasks with their generators (:func:`~dmptamp.bench.experiments.make_tasks`).
        system: The solver's description (kind ``dmptamp``; each worker builds it once).
        cluster: Where the tasks go.
        seed: Recorded in the results.
        video_path: When given, the first task is recorded to this MP4 file (on its worker, the
            file travels back by value).
        progress: Called after each task, in the order they finish, with its index and record.
        settings: Extra settings recorded in the results.
        video_fps: Frames per simulated second of the video.
        warm_up: Each worker solves the first task once, unrecorded, before its first task.
        faults: Faults to inject into every task's world (as :func:`run_specs`).
        session: A connected Ray to use (None: connect for this run).
        task_fn: What each Ray task runs (default :func:`experiment_task`; a module-level
            function with its arguments, e.g. one that wraps it).
    """
    if session is None:
        with ray_session(cluster) as own:
            return run_specs_distributed(
                experiment, specs, system, cluster, seed=seed, video_path=video_path,
                progress=progress, settings=settings, video_fps=video_fps, warm_up=warm_up,
                faults=faults, session=own, task_fn=task_fn,
            )  # fmt: skip
    settings = dict(settings or {})
    if faults is not None:
        settings["faults"] = faults.to_dict()
    warm = specs[0] if warm_up and specs else None
    calls = [
        (experiment, system, spec, rng, faults, warm, video_fps if video_path and i == 0 else None)
        for i, (spec, rng) in enumerate(specs)
    ]
    attempts = cluster.max_retries + 1

    def record_of(i: int, out: Any) -> TaskRecord:
        if isinstance(out, TaskOutcome):
            return out.record
        return TaskRecord(specs[i][0], worker_lost(out, attempts), 0.0)

    def done(i: int, out: Any) -> None:
        if progress is not None:
            progress(i, record_of(i, out))

    outs = map_remote(session, task_fn or experiment_task, calls, done)
    cold = {o.worker: o.cold_start_s for o in outs if isinstance(o, TaskOutcome)}
    if warm is not None:
        settings |= _cold_start({k: v for k, v in cold.items() if v is not None})
    settings["distributed"] = session.settings()
    first = outs[0] if outs else None
    if video_path is not None and isinstance(first, TaskOutcome) and first.video is not None:
        Path(video_path).write_bytes(first.video)
    records = tuple(record_of(i, o) for i, o in enumerate(outs))
    return ExperimentResult(experiment, seed, system.name, records, settings)


def map_comparison(
    jobs: Sequence[ComparisonJob],
    cluster: Cluster,
    progress: Callable[[ComparisonRecord], None] | None = None,
) -> tuple[list[ComparisonRecord], dict[str, float], dict[str, Any]]:
    """Every comparison job as a Ray task (:func:`comparison_job`); (records in the order of
    ``jobs``, each system's cold start (median over the workers that built it), the engine's
    settings with every worker's cold starts)."""
    attempts = cluster.max_retries + 1

    def record_of(i: int, out: Any) -> ComparisonRecord:
        if isinstance(out, tuple):
            return out[0]
        job = jobs[i]
        lost = worker_lost(out, attempts)
        return ComparisonRecord(job.system.name, job.plan_length, job.seed_index, job.task, lost)

    def done(i: int, out: Any) -> None:
        if progress is not None:
            progress(record_of(i, out))

    with ray_session(cluster) as session:
        outs = map_remote(session, comparison_job, [(j,) for j in jobs], done)
    by_system: dict[str, dict[str, float]] = {}
    for out in outs:
        if isinstance(out, tuple):
            record, worker, cold = out
            by_system.setdefault(record.system, {})[worker] = cold
    cold_start = {name: float(np.median(list(v.values()))) for name, v in by_system.items()}
    engine = session.settings() | {"cold_start_s_workers": by_system}
    return [record_of(i, o) for i, o in enumerate(outs)], cold_start, engine


__all__ = [
    "INSTALL_HINT",
    "MAX_RETRIES",
    "Cluster",
    "DistributedError",
    "Session",
    "TaskOutcome",
    "cluster_of",
    "comparison_job",
    "experiment_task",
    "map_comparison",
    "map_remote",
    "ray_session",
    "run_specs_distributed",
    "worker_lost",
]
