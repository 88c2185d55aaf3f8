"""Soak: many tasks in one process, memory watched (RSS should stay flat).

Run: ``.venv/bin/python benchmarks/bench_soak.py [--tasks 1000] [--every 100] [--types]``.
Solves ``--tasks`` tasks one after the other in this process with the cached default policy,
alternating the ``standard`` and ``generalize`` experiments (design.md §9; task i of either is
``make_tasks(experiment, ., seed)[j]`` for consecutive seeds, each task in a new world, as
``dmptamp run`` builds them), and prints the resident set size — current (``VmRSS`` of
``/proc/self/status``) and the peak (``resource.getrusage``) — at the start, every ``--every``
tasks and at the end, with the live objects tracked by the garbage collector; ``--types`` adds the
object types whose counts grew most since the previous report. Every failed task is printed.
Exits 1 when any task failed.

A flat run ends with about the RSS it had after its first report; the growth per 100 tasks is
printed beside each report.
"""

from __future__ import annotations

import argparse
import gc
import os
import resource
import sys
import time
from collections import Counter

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from dmptamp.bench.experiments import TaskRecord, make_tasks, run_specs
from dmptamp.policy import default_policy
from dmptamp.tamp import DmpTampSolver

EXPERIMENTS = ("standard", "generalize")
#: Tasks drawn per seed of each experiment (the experiments' own default, design.md §9).
PER_SEED = 20


def rss_mb() -> tuple[float, float]:
    """(current, peak) resident set size of this process [MB]."""
    current = 0.0
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                current = int(line.split()[1]) / 1024  # kB
                break
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux
    return current, peak


def type_counts() -> Counter[str]:
    """Live objects tracked by the garbage collector, by type name."""
    return Counter(type(o).__qualname__ for o in gc.get_objects())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=1000, help="tasks in all (default 1000)")
    parser.add_argument("--every", type=int, default=100, help="tasks between reports")
    parser.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--types", action="store_true", help="print the growing object types")
    args = parser.parse_args()
    if args.tasks < 1 or args.every < 1:
        parser.error("--tasks and --every must be >= 1")

    solver = DmpTampSolver(default_policy())
    cur0, peak0 = rss_mb()
    print(f"start: RSS {cur0:.0f} MB, max {peak0:.0f} MB", flush=True)
    # the tasks, lazily: task k is experiment k % 2, its (k // 2)-th task of that experiment
    queues: dict[str, list] = {e: [] for e in EXPERIMENTS}
    next_seed = dict.fromkeys(EXPERIMENTS, args.seed)

    def next_spec(experiment: str) -> tuple:
        if not queues[experiment]:
            queues[experiment] = make_tasks(experiment, PER_SEED, next_seed[experiment])
            next_seed[experiment] += 1
        return queues[experiment].pop(0)

    failures: list[tuple[str, TaskRecord]] = []
    walls: list[float] = []
    last_types = type_counts() if args.types else Counter()
    last_rss, last_k = cur0, 0
    first_report: float | None = None
    t0 = time.perf_counter()
    for k in range(args.tasks):
        experiment = EXPERIMENTS[k % 2]
        spec = next_spec(experiment)
        result = run_specs(experiment, [spec], solver, warm_up=k == 0)
        record = result.tasks[0]
        walls.append(record.wall_s)
        if not record.result.ok:
            failures.append((experiment, record))
            seed = record.spec.seed
            print(
                f"FAIL task {k} ({experiment} seed {seed[0]} index {seed[1]}): "
                f"{record.result.status.value}: {record.result.message}",
                flush=True,
            )
        done = k + 1
        if done % args.every == 0 or done == args.tasks:
            gc.collect()
            cur, peak = rss_mb()
            first_report = cur if first_report is None else first_report
            rate = (cur - last_rss) / (done - last_k) * 100
            print(
                f"after {done:5d} tasks: RSS {cur:.0f} MB (+{rate:.1f} MB per 100 tasks), "
                f"max {peak:.0f} MB, gc objects {len(gc.get_objects())}, "
                f"{time.perf_counter() - t0:.0f} s",
                flush=True,
            )
            if args.types:
                counts = type_counts()
                grown = (counts - last_types).most_common(8)
                print("  grown: " + ", ".join(f"{name} +{n}" for name, n in grown))
                last_types = counts
            last_rss, last_k = cur, done
    cur, peak = rss_mb()
    print(
        f"end: {args.tasks} tasks, {args.tasks - len(failures)} succeeded; RSS {cur:.0f} MB "
        f"(start {cur0:.0f} MB, first report {first_report:.0f} MB), max {peak:.0f} MB; "
        f"median task {1e3 * float(np.median(walls)):.0f} ms"
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
