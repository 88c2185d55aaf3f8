"""dmptamp against the baselines, side by side on the same scenes (design.md §11).

For each plan length N (block moves, fairness rule 2) and seed, one full-assignment task on the
standard scene (design.md §2) whose optimal plan has exactly N moves
(:func:`dmptamp.symbolic.task_with_plan_length`). Every system solves the same task in a freshly
built world of the same scene, through the same :class:`~dmptamp.tamp.interface.TampSolver`
interface; the trajectories of all are validated and executed by the same simulator code, so
success is judged alike, and every movement's robot time and TCP path length come from the same
time-optimal parameterisation (fairness rule 10). Systems (:func:`default_systems`):

* ``dmptamp``: the shape-policy pipeline in the requested task-planning mode (default satisficing);
* ``dmptamp-optimal``: the same in optimal mode, the like-for-like row (IDTMP returns shortest
  plans; fairness rule 3), present when the requested mode is satisficing;
* ``idtmp``: :class:`~dmptamp.baselines.idtmp.solver.IdtmpSolver` (incremental Z3 + RRT-Connect);
* ``classical``: :class:`~dmptamp.baselines.classical.ClassicalSolver`: dmptamp's own task
  planner, then the same RRT-Connect refinement as ``idtmp`` (fairness rule 9);
* ``classical-fd``: the same with Fast Downward as the task planner (a process per call).

Times are online compute, one definition for every system (:mod:`dmptamp.tamp.records`): task
planning plus every online stage (observation, encoding, policy, rollout, IK, sampling-based
planning, validation, checks); time parameterisation, path metrics and simulated execution are
outside it. Tasks not finished within the wall-clock limit count against ``success_rate`` and
enter the time statistics with the time they used (so those medians are lower bounds;
``n_timeouts`` says how many).

The unit of work is :func:`solve_one` on a :class:`ComparisonJob` (a :class:`SystemSpec`, a task
and its seeds; both picklable): :func:`run_comparison` maps it over :func:`comparison_jobs` in
this process, and another runner may map it over worker processes instead, with the same results
(each worker builds a system once, loads its policy once and solves the unrecorded cold-start
task first, as this process does). Those values (:class:`SystemSpec`, :class:`ComparisonJob`,
:class:`ComparisonRecord`, :class:`ComparisonResult`) are defined in
:mod:`dmptamp.bench.compare_records` and importable from here.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dmptamp.bench.compare_records import (
    CACHING,
    FORMAT_VERSION,
    SYSTEM_KINDS,
    CompareError,
    ComparisonJob,
    ComparisonRecord,
    ComparisonResult,
    SystemSpec,
)
from dmptamp.io import read_json
from dmptamp.stats import stats
from dmptamp.symbolic.task import Task
from dmptamp.tamp.interface import TampSolver
from dmptamp.tamp.records import SolveResult, SolveStatus

if TYPE_CHECKING:
    from dmptamp.bench.distributed import Cluster

logger = logging.getLogger(__name__)

#: IDTMP's own published task-planning times (Dantam et al. IJRR 2018, as read off its plot by the
#: thesis; design.md §9): plan length -> seconds. Shown only labelled "as published".
PUBLISHED_IDTMP_TASK_S: dict[int, float] = {5: 0.02, 8: 1.4, 10: 16.0, 11: 50.0}
#: IDTMP's published motion-planning time range [s] (design.md §9).
PUBLISHED_IDTMP_MOTION_S: tuple[float, float] = (1.0, 11.0)
#: VAMP's published planning times (W. Thomason, Z. Kingston, L. E. Kavraki, "Motions in
#: Microseconds via Vectorized Sampling-Based Planning", ICRA 2024; the same figures in VAMP's
#: own benchmark output for the Panda, ``scripts/README.md`` of its repository): median
#: RRT-Connect planning time on MotionBenchMaker's Panda problems on one CPU core, and the median
#: of planning + path simplification [s]. Not rerun (design.md §11, rule 10): the registry holds
#: only VAMP's source package, whose build fetches its C++ dependencies from outside the
#: registries.
PUBLISHED_VAMP = {
    "label": (
        "VAMP as published (not rerun: VAMP cannot be built from the package registries here)"
    ),
    "source": (
        'W. Thomason, Z. Kingston, L. E. Kavraki, "Motions in Microseconds via Vectorized '
        'Sampling-Based Planning", ICRA 2024'
    ),
    "median_planning_s": 35e-6,
    "median_planning_with_simplification_s": 99e-6,
    "problems": "MotionBenchMaker's Franka Emika Panda problems (RRT-Connect, 699 of 700 solved)",
    "hardware": "one core of a consumer desktop CPU (AMD Ryzen 9 7950X)",
}

#: What every system of a process shares (for ``compare.json``).
CACHING_SHARED = (
    "imported modules and the compiled numba kernels (IK, collision check, observation, "
    "timing, hFF), loaded by the cold-start tasks, serve every system of the process alike"
)

QUICK_PLAN_LENGTHS: tuple[int, ...] = (3, 5, 8)
QUICK_SEEDS = 1
STAT_KEYS = (
    "total_s", "task_s", "motion_s", "integration_s", "execution_s", "search_s", "encode_s",
    "robot_time_s", "tcp_path_length_m",
)  # fmt: skip
#: The statistics taken over the tasks that reached their goal only (a task that did not has no
#: executed path: its 0 would pull the median down).
PATH_KEYS = ("robot_time_s", "tcp_path_length_m")


def parse_plan_lengths(text: str) -> tuple[int, ...]:
    """Parse ``"3-11"``, ``"3,5,8"`` or ``"4"`` into sorted distinct plan lengths.

    Raises:
        CompareError: Malformed text or a length outside 1..12 (the 3x3 grid with 8 cubes).
    """
    out: set[int] = set()
    try:
        for part in text.split(","):
            lo, sep, hi = part.strip().partition("-")
            first, last = (int(lo), int(hi)) if sep else (int(lo), int(lo))
            if first > last:
                raise ValueError
            out.update(range(first, last + 1))
    except ValueError:
        raise CompareError(
            f"--plan-lengths {text!r}: expected a range like 3-11, a list like 3,5,8 or a number"
        ) from None
    bad = sorted(n for n in out if not 1 <= n <= 12)
    if bad:
        raise CompareError(
            f"--plan-lengths: {bad} out of range; a 3x3 grid with 8 cubes allows 1..12 moves"
        )
    return tuple(sorted(out))


def summarise_rows(records: Sequence[ComparisonRecord]) -> tuple[dict[str, Any], ...]:
    """One row per (system, plan length), by plan length, then in the order the systems ran:
    time statistics over seeds, robot-time and path-length statistics over the seeds that
    reached their goal (:data:`PATH_KEYS`), success rate, counters."""
    tasks = [r.to_dict() for r in records]
    order = list(dict.fromkeys(r["system"] for r in tasks))  # the systems in the run's order
    keys = sorted(
        {(r["system"], r["plan_length"]) for r in tasks}, key=lambda k: (k[1], order.index(k[0]))
    )
    rows = []
    for system, n in keys:
        group = [r for r in tasks if r["system"] == system and r["plan_length"] == n]
        ok = [r for r in group if r["status"] == SolveStatus.SUCCESS.value]
        row: dict[str, Any] = {"system": system, "plan_length": n, "n_tasks": len(group)}
        for key in STAT_KEYS:
            # robot time and path exist only where the task was carried out: over those tasks
            over = ok if key in PATH_KEYS else group
            row[key] = stats(r[key] for r in over).to_dict()
        row["success_rate"] = len(ok) / len(group)
        row["n_timeouts"] = sum(r["status"] == SolveStatus.TIMEOUT.value for r in group)
        row["plan_lengths_executed"] = sorted({r["executed_plan_length"] for r in ok})
        counter_names = sorted({k for r in group for k in r["counters"]})
        for name in ("smt_checks", "motion_queries"):
            if name in counter_names:
                row[name] = stats(r["counters"].get(name, 0) for r in group).to_dict()
        row["counters"] = {
            name: stats(r["counters"].get(name, 0) for r in group).to_dict()
            for name in counter_names
        }
        rows.append(row)
    return tuple(rows)


def ratios(
    rows: Sequence[Mapping[str, Any]],
    baselines: Sequence[str] | None = None,
    references: Sequence[str] | None = None,
) -> tuple[dict[str, Any], ...]:
    """Per plan length: each baseline's median online total over each dmptamp system's.

    Args:
        rows: :func:`summarise_rows` output.
        baselines: The systems divided (default: every system whose name does not start with
            ``dmptamp``).
        references: The systems divided by (default: those whose name starts with ``dmptamp``).

    Returns:
        One entry per plan length: ``plan_length`` and ``<baseline>_over_<reference>``.
    """
    names = sorted({str(r["system"]) for r in rows})
    refs = (
        list(references)
        if references is not None
        else [s for s in names if s.startswith("dmptamp")]
    )
    bases = list(baselines) if baselines is not None else [s for s in names if s not in refs]
    out = []
    for n in sorted({r["plan_length"] for r in rows}):
        at = {r["system"]: r for r in rows if r["plan_length"] == n}
        entry: dict[str, Any] = {"plan_length": n}
        for base in bases:
            if base not in at or at[base]["total_s"]["median"] is None:
                continue
            for ref in refs:
                own = at[ref]["total_s"]["median"] if ref in at else None
                if own:
                    entry[f"{base}_over_{ref}"] = at[base]["total_s"]["median"] / own
        if len(entry) > 1:
            out.append(entry)
    return tuple(out)


def read_training_time(policy_dir: str | os.PathLike[str] | None) -> dict[str, Any] | None:
    """dmptamp's offline training seconds from ``train.json`` in ``policy_dir`` (None if absent)."""
    if policy_dir is None:
        return None
    path = Path(policy_dir) / "train.json"
    if not path.is_file():
        return None
    data = read_json(path)
    seconds = data.get("seconds", data) if isinstance(data, dict) else {}
    keys = ("demonstration", "pi2", "policy", "total")
    found = {k: float(seconds[k]) for k in keys if isinstance(seconds.get(k), (int, float))}
    return {"source": str(path), "seconds": found} if found else None


def _default_policy_dir(formulation: str = "thesis") -> Path:
    from dmptamp.policy.default import cache_dir

    return cache_dir(formulation)


def make_tasks(
    plan_lengths: Sequence[int], n_seeds: int, seed: int = 0
) -> list[tuple[int, int, Task]]:
    """The seeded comparison tasks: (plan length, seed index, task) with optimal length N."""
    from dmptamp.symbolic import task_with_plan_length

    out = []
    for n in plan_lengths:
        for i in range(n_seeds):
            rng = np.random.default_rng([seed, n, i])
            out.append((n, i, task_with_plan_length(rng, n, name=f"len{n:02d}-seed{i}")))
    return out


def default_systems(
    task_planning: str = "satisficing",
    time_limit_s: float = 120.0,
    *,
    timing: str = "optimal",
    policy_dir: str | os.PathLike[str] | None = None,
    fast_downward: bool = True,
) -> tuple[SystemSpec, ...]:
    """The comparison's rows: dmptamp (and its optimal mode when ``task_planning`` is
    satisficing), the IDTMP-style baseline, the classical row (and ``classical-fd``).

    Args:
        task_planning: The ``dmptamp`` row's task-planning mode; the classical rows plan in the
            same mode (the same planner call).
        time_limit_s: The baselines' online-compute limit per task [s].
        timing: How every system's movements run (``"optimal"`` or ``"fixed"``; robot time is
            the time-optimal one either way).
        policy_dir: dmptamp's policy (None: the cached default policy).
        fast_downward: Add ``classical-fd``.

    Returns:
        The specs, numbered in order (``stream``): dmptamp first, then the others as listed.
    """
    from dmptamp.baselines.config import ClassicalConfig
    from dmptamp.baselines.idtmp.config import IdtmpConfig
    from dmptamp.tamp.config import ExecutiveConfig, TampConfig

    if task_planning not in ("satisficing", "optimal"):
        raise CompareError(
            f"unknown task-planning mode {task_planning!r}; valid: satisficing, optimal"
        )
    if timing not in ("optimal", "fixed"):
        raise CompareError(f"unknown timing {timing!r}; valid: optimal, fixed")
    tamp = TampConfig(executive=ExecutiveConfig(timing=timing))
    where = None if policy_dir is None else str(Path(policy_dir).resolve())  # for any worker
    specs: list[tuple[str, str, dict[str, Any]]] = [
        ("dmptamp", "dmptamp", {"mode": task_planning, "tamp": tamp, "policy_dir": where})
    ]
    if task_planning == "satisficing":
        specs.append(
            ("dmptamp-optimal", "dmptamp", {"mode": "optimal", "tamp": tamp, "policy_dir": where})
        )
    specs.append(
        ("idtmp", "idtmp", {"idtmp": IdtmpConfig(time_limit_s=time_limit_s, timing=timing)})
    )
    classical = ClassicalConfig(mode=task_planning, time_limit_s=time_limit_s, timing=timing)
    specs.append(("classical", "classical", {"classical": classical}))
    if fast_downward:
        fd = replace(classical, engine="fast-downward")
        specs.append(("classical-fd", "classical", {"classical": fd}))
    return tuple(SystemSpec(name, kind, k, **kw) for k, (name, kind, kw) in enumerate(specs))


def _load_policy(policy_dir: str | None) -> Any:
    """The policy in ``policy_dir`` or the cached default one, loaded once per process."""
    key = None if policy_dir is None else str(Path(policy_dir).resolve())
    if key not in _POLICIES:
        from dmptamp.policy import ShapePolicy, default_policy

        _POLICIES[key] = default_policy() if key is None else ShapePolicy.load(key)
    return _POLICIES[key]


_POLICIES: dict[str | None, Any] = {}
#: This process's solvers, built and warmed up once per spec: spec -> (solver, cold start [s]).
_PREPARED: dict[SystemSpec, tuple[TampSolver, float]] = {}


def build_solver(spec: SystemSpec, policy: Any = None) -> TampSolver:
    """The solver a spec describes.

    Args:
        spec: The system.
        policy: dmptamp's shape policy (kind ``dmptamp``; None: loaded from ``spec.policy_dir``,
            once per process).
    """
    if spec.kind == "dmptamp":
        from dmptamp.tamp.config import TampConfig
        from dmptamp.tamp.executive import DmpTampSolver
        from dmptamp.tamp.shapes import make_shape_source

        mode: Any = spec.mode
        policy = policy if policy is not None else _load_policy(spec.policy_dir)
        source = (spec.tamp or TampConfig()).executive.shapes  # read from spec.policy_dir
        shapes = make_shape_source(source, policy, policy_dir=spec.policy_dir)
        return DmpTampSolver(policy, mode=mode, config=spec.tamp, name=spec.name, shapes=shapes)
    from dmptamp.baselines import make_baseline

    if spec.kind == "idtmp":
        return make_baseline("idtmp", config=spec.idtmp, name=spec.name)
    return make_baseline("classical", config=spec.classical, name=spec.name)


def _solve(solver: TampSolver, task: Task, rng: np.random.Generator) -> tuple[SolveResult, float]:
    from dmptamp.sim import World

    t0 = time.perf_counter()
    world = World.for_task(task)
    build_s = time.perf_counter() - t0
    return solver.solve(task, world, rng), build_s


def warm_up(solver: TampSolver, root_seed: int = 0) -> tuple[float, float]:
    """Solve the unrecorded cold-start task (a 2-move task: first planner call, lazy imports,
    compiled kernels, caches primed); (cold-start seconds without the world's build, build s)."""
    warm_task = make_tasks((2,), 1, root_seed + 1)[0][2]
    t0 = time.perf_counter()
    _, build_s = _solve(solver, warm_task, np.random.default_rng([root_seed, 99]))
    return time.perf_counter() - t0 - build_s, build_s


def prepared_solver(spec: SystemSpec, root_seed: int = 0) -> tuple[TampSolver, float]:
    """This process's solver for ``spec``, built, and warmed up by :func:`warm_up`, on first
    use; (solver, its cold-start seconds)."""
    if spec not in _PREPARED:
        solver = build_solver(spec)
        _PREPARED[spec] = (solver, warm_up(solver, root_seed)[0])
    return _PREPARED[spec]


def _run_job(solver: TampSolver, job: ComparisonJob) -> ComparisonRecord:
    result, build_s = _solve(solver, job.task, np.random.default_rng(job.entropy))
    logger.info(
        "%s %s: %s, online %.3f s (task %.3f, motion %.3f), robot %.2f s",
        solver.name, job.task.name, result.status.value, result.timing.online_s,
        result.timing.task_s, result.timing.motion_s, result.robot_time_s,
    )  # fmt: skip
    return ComparisonRecord(
        job.system.name, job.plan_length, job.seed_index, job.task, result, build_s
    )


def solve_one(job: ComparisonJob) -> ComparisonRecord:
    """Solve one comparison job in this process (the unit of work a worker maps over).

    The job's solver is built once per process and spec, its policy loaded once, and the
    unrecorded cold-start task solved before its first recorded task
    (:func:`prepared_solver`), as :func:`run_comparison` does; the task's generator is seeded
    from ``job.entropy``, so the record does not depend on which process solves it.
    """
    solver, _ = prepared_solver(job.system, job.root_seed)
    return _run_job(solver, job)


def _run_jobs(
    systems: Sequence[SystemSpec],
    jobs: Sequence[ComparisonJob],
    policy: Any,
    seed: int,
    progress: Callable[[ComparisonRecord], None] | None,
) -> tuple[list[ComparisonRecord], dict[str, float], list[float]]:
    """Every job in this process, each system built and warmed up first; (records, cold start
    seconds per system, every world's build seconds)."""
    cold: dict[str, float] = {}
    build_times = []
    solvers: dict[str, TampSolver] = {}
    for spec in systems:  # cold start (first planner call, imports done lazily) apart
        solver = build_solver(spec, policy if spec.kind == "dmptamp" else None)
        cold[spec.name], build_s = warm_up(solver, seed)
        build_times.append(build_s)
        solvers[spec.name] = solver
    records = []
    for job in jobs:
        record = _run_job(solvers[job.system.name], job)
        build_times.append(record.world_build_s)
        records.append(record)
        if progress is not None:
            progress(record)
    return records, cold, build_times


def comparison_jobs(
    systems: Sequence[SystemSpec], tasks: Sequence[tuple[int, int, Task]], root_seed: int = 0
) -> list[ComparisonJob]:
    """Every system on every task, in the order the comparison runs them (task-major)."""
    return [ComparisonJob(spec, n, i, task, root_seed) for n, i, task in tasks for spec in systems]


def run_comparison(
    plan_lengths: Sequence[int] | None = None,
    n_seeds: int | None = None,
    *,
    task_planning: Literal["satisficing", "optimal"] = "satisficing",
    quick: bool = False,
    seed: int = 0,
    policy: Any = None,
    policy_dir: str | os.PathLike[str] | None = None,
    time_limit_s: float = 120.0,
    timing: Literal["optimal", "fixed"] = "optimal",
    systems: Sequence[SystemSpec] | None = None,
    progress: Callable[[ComparisonRecord], None] | None = None,
    cluster: Cluster | None = None,
) -> ComparisonResult:
    """Run every system on every comparison task and summarise.

    Args:
        plan_lengths: Plan lengths in moves (default 3..11; ``quick``: 3, 5, 8).
        n_seeds: Tasks per plan length (default 5; ``quick``: 1).
        task_planning: dmptamp's task-planning mode for the ``dmptamp`` row (and the classical
            rows').
        quick: The small run (``dmptamp compare --quick``, the demo report).
        seed: Root seed of the tasks and solvers.
        policy: dmptamp's shape policy (default: loaded from ``policy_dir``, else
            ``dmptamp.policy.default_policy()``).
        policy_dir: Where the policy (and its ``train.json``) is (default: the default policy's
            cache directory of the policy's formulation).
        time_limit_s: Wall-clock limit of the baselines' online compute per task [s].
        timing: How every system's movements run (``ExecutiveConfig.timing``,
            ``IdtmpConfig.timing``, ``ClassicalConfig.timing``); robot time is the time-optimal
            one either way.
        systems: Override the systems (default :func:`default_systems`).
        progress: Called with each task record as it finishes.
        cluster: Solve the jobs as Ray tasks there (:mod:`dmptamp.bench.distributed`; each
            worker builds and warms up each system once); None: in this process.

    Returns:
        The :class:`ComparisonResult`.
    """
    if task_planning not in ("satisficing", "optimal"):
        raise CompareError(
            f"unknown task-planning mode {task_planning!r}; valid: satisficing, optimal"
        )
    lengths = (
        tuple(plan_lengths)
        if plan_lengths
        else (QUICK_PLAN_LENGTHS if quick else tuple(range(3, 12)))
    )
    seeds = n_seeds if n_seeds is not None else (QUICK_SEEDS if quick else 5)
    if seeds < 1:
        raise CompareError(f"--seeds must be >= 1, got {seeds}")
    if time_limit_s <= 0:
        raise CompareError(f"time limit must be > 0, got {time_limit_s}")
    if systems is None:
        systems = default_systems(task_planning, time_limit_s, timing=timing, policy_dir=policy_dir)
    names = [s.name for s in systems]
    if len(set(names)) != len(names) or len({s.stream for s in systems}) != len(systems):
        raise CompareError(f"systems need distinct names and streams, got {names}")
    uses_policy = any(s.kind == "dmptamp" for s in systems)
    if uses_policy and policy is None:
        # one policy for every dmptamp row, loaded once (a worker loads it by directory)
        dirs = {s.policy_dir for s in systems if s.kind == "dmptamp"}
        policy = _load_policy(dirs.pop()) if len(dirs) == 1 else None
    if policy_dir is None and policy is not None:
        policy_dir = _default_policy_dir(str(getattr(policy, "formulation", "thesis")))
    tasks = make_tasks(lengths, seeds, seed)
    jobs = comparison_jobs(systems, tasks, seed)
    engine: dict[str, Any] = {}
    if cluster is not None:
        from dmptamp.bench.distributed import map_comparison

        records, cold, engine = map_comparison(jobs, cluster, progress)
        lost = SolveStatus.WORKER_LOST
        build_times = [r.world_build_s for r in records if r.result.status is not lost]
    else:
        records, cold, build_times = _run_jobs(systems, jobs, policy, seed, progress)
    cold["world_build_s_median"] = float(np.median(build_times)) if build_times else 0.0
    rows = summarise_rows(records)
    settings: dict[str, Any] = {
        "plan_lengths": list(lengths),
        "seeds": seeds,
        "seed": seed,
        "task_planning": task_planning,
        "quick": quick,
        "time_limit_s": time_limit_s,
        "timing": timing,
        "systems": names,
        "caching": {s.name: s.caching for s in systems},
        "caching_shared": CACHING_SHARED,
        "scene": "design.md §2 standard: 3x3 cells, pitch 0.10 x 0.15 m, 8 cubes of 0.04 m",
        "times": (
            "online compute [s], one definition for every system: task planning + every online "
            "stage (observation, encoding, policy, rollout, IK, sampling-based planning, "
            "validation, checks); time parameterisation, path metrics and simulated execution "
            "excluded"
        ),
        "robot_time": (
            "robot time [s] and TCP path length [m] per task: every movement that ran, from the "
            "shared time-optimal parameterisation (dmptamp.timing), whatever --timing says"
        ),
    }
    if engine:
        settings["distributed"] = engine
    return ComparisonResult(
        settings=settings,
        rows=rows,
        tasks=tuple(records),
        ratios=ratios(rows),
        training=read_training_time(policy_dir) if uses_policy else None,
        cold_start=cold,
        published={
            "label": "IDTMP as published (Dantam et al. IJRR 2018; design.md §9; not rerun)",
            "task_s": {str(k): v for k, v in PUBLISHED_IDTMP_TASK_S.items()},
            "motion_s_range": list(PUBLISHED_IDTMP_MOTION_S),
            "vamp": dict(PUBLISHED_VAMP),
        },
    )


__all__ = [
    "CACHING",
    "CACHING_SHARED",
    "FORMAT_VERSION",
    "PUBLISHED_IDTMP_MOTION_S",
    "PUBLISHED_IDTMP_TASK_S",
    "PUBLISHED_VAMP",
    "QUICK_PLAN_LENGTHS",
    "QUICK_SEEDS",
    "STAT_KEYS",
    "SYSTEM_KINDS",
    "CompareError",
    "ComparisonJob",
    "ComparisonRecord",
    "ComparisonResult",
    "SystemSpec",
    "build_solver",
    "comparison_jobs",
    "default_systems",
    "make_tasks",
    "parse_plan_lengths",
    "prepared_solver",
    "ratios",
    "read_training_time",
    "run_comparison",
    "solve_one",
    "summarise_rows",
    "warm_up",
]
