"""Benchmark of the distributed engine: serial against ``--workers N`` on Ray (docs/distributed.md).

Run: ``.venv/bin/python benchmarks/bench_distributed.py [--tasks 40] [--workers 2] [--quick]``.
Prints, for the same standard tasks (seed 3) and the default policy:

1. the wall time of the serial run (solver built, cold-start task, every task) and of the
   distributed one (Ray started, each worker's start-up and cold-start task, every task, Ray
   stopped), and their ratio (target: ``--workers 2`` faster than serial at 40 tasks);
2. Ray's start-up cost (``ray.init``) and each worker's cold start;
3. from how many tasks the distributed run pays off: each run's finishing times are fitted as
   ``fixed + n · per_task`` and the two lines crossed.

The records of the two runs are checked to be equal but for the timings. On a shared 2-core
machine the figures depend on the load: quote them with it (``os.getloadavg``); ``--repeats``
alternates the two runs and prints medians.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from dmptamp.bench.compare import build_solver
from dmptamp.bench.compare_records import SystemSpec
from dmptamp.bench.distributed import Cluster, ray_session, run_specs_distributed
from dmptamp.bench.experiments import ExperimentResult, TaskRecord, make_tasks, run_specs
from dmptamp.policy import default_policy
from dmptamp.policy.default import cache_dir
from dmptamp.tamp.config import TampConfig


def fit(finished: list[float]) -> tuple[float, float]:
    """``finished[k]`` (seconds until k + 1 tasks were done) as ``fixed + (k + 1) · per_task``."""
    n = np.arange(1, len(finished) + 1, dtype=float)
    per_task, fixed = np.polyfit(n, np.sort(np.asarray(finished)), 1)
    return float(fixed), float(per_task)


def same_records(a: ExperimentResult, b: ExperimentResult) -> bool:
    """Plans, movement inputs, statuses and counters of every task equal."""
    return all(
        x.result.status is y.result.status
        and x.result.plan == y.result.plan
        and [m.inputs for m in x.result.movements()] == [m.inputs for m in y.result.movements()]
        and dict(x.result.counters) == dict(y.result.counters)
        for x, y in zip(a.tasks, b.tasks, strict=True)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=40, help="standard tasks (40)")
    parser.add_argument("--workers", type=int, default=2, help="Ray workers (2)")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each, alternated (1)")
    parser.add_argument("--quick", action="store_true", help="8 tasks")
    args = parser.parse_args()
    n = 8 if args.quick else args.tasks
    default_policy()  # trained into the cache if there is none, before anything is timed
    system = SystemSpec("dmptamp", "dmptamp", 0, tamp=TampConfig(), policy_dir=str(cache_dir()))
    print(f"{n} standard tasks (seed 3), load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} "
          f"CPUs")  # fmt: skip

    runs: dict[str, list[Run]] = {"serial": [], "distributed": []}
    for rep in range(args.repeats):  # alternate the order: the machine's load drifts
        order = ("serial", "distributed") if rep % 2 == 0 else ("distributed", "serial")
        for kind in order:
            run = serial_run(system, n) if kind == "serial" else distributed_run(system, n, args)
            runs[kind].append(run)
            print(f"  {kind:<11} {run.wall_s:6.1f} s  (load {os.getloadavg()[0]:.1f})")
    serial, dist = runs["serial"], runs["distributed"]
    serial_s = float(np.median([r.wall_s for r in serial]))
    dist_s = float(np.median([r.wall_s for r in dist]))
    cold = dist[-1].result.settings["cold_start_s_workers"]
    print(f"serial:         {serial_s:6.1f} s median of {len(serial)} (cold start "
          f"{serial[-1].result.settings['cold_start_s']:.1f} s, task median "
          f"{per_task(serial[-1].result.tasks):.2f} s)")  # fmt: skip
    print(f"--workers {args.workers}:    {dist_s:6.1f} s median of {len(dist)} (Ray start-up "
          f"{np.median([r.start_s for r in dist]):.1f} s, worker cold starts "
          f"{', '.join(f'{v:.1f}' for v in cold.values())} s, task median "
          f"{per_task(dist[-1].result.tasks):.2f} s)")  # fmt: skip
    verdict = "faster" if dist_s < serial_s else "slower"
    print(f"serial / distributed wall time: {serial_s / dist_s:.2f}x ({verdict} with "
          f"{args.workers} workers)")  # fmt: skip
    fs, ps = (float(np.median(v)) for v in zip(*(fit(r.finished) for r in serial), strict=True))
    fd, pd = (float(np.median(v)) for v in zip(*(fit(r.finished) for r in dist), strict=True))
    print(f"fit serial:      {fs:5.1f} s + n x {ps:.2f} s")
    print(f"fit distributed: {fd:5.1f} s + n x {pd:.2f} s")
    if pd < ps:
        print(f"pays off from {max(1, int(np.ceil((fd - fs) / (ps - pd))))} tasks")
    else:
        print("does not pay off here: a distributed task is not cheaper than a serial one")
    same = all(same_records(a.result, b.result) for a in serial for b in dist)
    print(f"same plans, inputs, statuses and counters: {same}")


@dataclass(frozen=True)
class Run:
    """One timed run: its wall seconds, when each task finished, Ray's start-up, the result."""

    wall_s: float
    finished: list[float]
    start_s: float
    result: ExperimentResult


def per_task(records: tuple[TaskRecord, ...]) -> float:
    return float(np.median([r.wall_s for r in records]))


def serial_run(system: SystemSpec, n: int) -> Run:
    """Solver built, cold-start task, every task, in this process."""
    done: list[float] = []
    t0 = time.perf_counter()
    solver = build_solver(system)
    result = run_specs(
        "standard",
        make_tasks("standard", n, 3),
        solver,
        progress=lambda _i, _r: done.append(time.perf_counter() - t0),
    )
    return Run(time.perf_counter() - t0, done, 0.0, result)


def distributed_run(system: SystemSpec, n: int, args: argparse.Namespace) -> Run:
    """Ray started, each worker's start-up and cold-start task, every task, Ray stopped."""
    done: list[float] = []
    t0 = time.perf_counter()
    with ray_session(Cluster(workers=args.workers)) as session:
        result = run_specs_distributed(
            "standard", make_tasks("standard", n, 3), system, session.cluster,
            progress=lambda _i, _r: done.append(time.perf_counter() - t0), session=session,
        )  # fmt: skip
    return Run(time.perf_counter() - t0, done, session.start_s, result)


if __name__ == "__main__":
    main()
