"""Generalisation at scale: the ``generalize`` experiment (design.md §9) over many seeds.

Run: ``.venv/bin/python benchmarks/bench_generalize.py [--seeds 0-24] [--tasks-per-seed 20]``.
Solves ``len(seeds) × tasks-per-seed`` generalisation tasks (default 25 × 20 = 500) with the cached
default policy and the default executive (as ``dmptamp run --experiment generalize`` does), prints
every failed task with its class (task status, the failing action's movement and its status, the
colliding pair when there is one, the scene's cube size and height) and every action that needed
more than one attempt, then the failures counted by class and the totals: tasks, succeeded,
actions at the first attempt, wall time and the median task time. Exits 1 when any task failed.

``--workers N`` (N > 1) runs the tasks on a local Ray of N processes
(``dmptamp.bench.distributed``, the ``distributed`` extra).

Wall times on the shared 2-core machine are noisy: quote medians.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from dmptamp.bench.experiments import TaskRecord, make_tasks, run_specs
from dmptamp.policy import default_policy
from dmptamp.tamp import DmpTampSolver
from dmptamp.tamp.records import MovementRecord


def parse_seeds(text: str) -> list[int]:
    """``"0-24"``, ``"3"`` or ``"0,2,5-7"`` -> the seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            first, last = (int(lo), int(hi)) if sep else (int(lo), int(lo))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{part!r} is not a seed or a range like 0-24"
            ) from None
        if last < first:
            raise argparse.ArgumentTypeError(f"empty range {part!r}")
        seeds.extend(range(first, last + 1))
    if not seeds:
        raise argparse.ArgumentTypeError("no seeds given")
    return seeds


@dataclass(frozen=True)
class Failure:
    """One failed task and what failed in it."""

    seed: tuple[int, ...]
    status: str
    action: str  # "cube (r, c) -> (r, c)" of the failing action, or "" (no plan)
    attempts: int
    movement: str  # kind of the failing movement, or ""
    movement_status: str
    pair: tuple[str, str] | None  # colliding pair, robot or held cube first
    cube_size: float
    cube_height: float
    message: str

    @property
    def cls(self) -> tuple[str, str, str, str]:
        """The failure's class: task status, movement kind, movement status, colliding pair
        (a cube's own name left out so that like collisions count together)."""
        pair = "" if self.pair is None else " / ".join(_kind(b) for b in self.pair)
        return (self.status, self.movement, self.movement_status, pair)


def _kind(body: str) -> str:
    """A body's class for grouping: ``cube3`` -> ``cube``, other bodies as they are."""
    return "cube" if body.startswith("cube") and body[4:].isdigit() else body


def _pair(m: MovementRecord) -> tuple[str, str] | None:
    if m.goal_collision is not None:
        return m.goal_collision
    return next((s.bodies for s in reversed(m.shapes_tried) if s.bodies is not None), None)


def failure(record: TaskRecord) -> Failure:
    """What failed in a task that did not succeed."""
    result = record.result
    variation = record.spec.variation
    action, attempts, moved = "", 0, None
    failed = [a for a in result.actions if not a.ok]
    if failed:
        a = failed[-1]
        action = f"{a.action.cube} {a.action.from_cell} -> {a.action.to_cell}"
        attempts = len(a.attempts)
        for attempt in reversed(a.attempts):
            bad = [m for m in attempt.movements if not m.ok]
            if bad:
                moved = bad[0]
                break
    return Failure(
        seed=record.spec.seed,
        status=result.status.value,
        action=action,
        attempts=attempts,
        movement="" if moved is None else moved.kind,
        movement_status="" if moved is None else moved.status.value,
        pair=None if moved is None else _pair(moved),
        cube_size=variation.cube_size,
        cube_height=variation.cube_height,
        message=(moved.message if moved is not None and moved.message else result.message),
    )


def print_retries(record: TaskRecord) -> None:
    """Every action of a task that needed more than one attempt, and why its first failed."""
    for a in record.result.actions:
        if a.ok and len(a.attempts) == 1:
            continue
        first = a.attempts[0]
        bad = next((m for m in first.movements if not m.ok), None)
        why = first.message or "the check after the place failed"
        if bad is not None:
            pair = _pair(bad)
            hit = "" if pair is None else f", {pair[0]} hits {pair[1]}"
            why = f"{bad.kind} {bad.status.value}{hit}: {bad.message}"
        seed = record.spec.seed
        print(
            f"RETRY seed {seed[0]} task {seed[1]:02d}: action {a.index} {a.action.cube} "
            f"{a.action.from_cell} -> {a.action.to_cell}, {len(a.attempts)} attempts "
            f"({'ok' if a.ok else 'failed'}); first attempt: {why}",
            flush=True,
        )


def print_failure(f: Failure) -> None:
    pair = "-" if f.pair is None else f"{f.pair[0]} hits {f.pair[1]}"
    print(
        f"FAIL seed {f.seed[0]} task {f.seed[1]:02d}: {f.status}; action {f.action or '-'} "
        f"({f.attempts} attempts); movement {f.movement or '-'} {f.movement_status or '-'}; "
        f"pair {pair}; L̂ {1e3 * f.cube_size:.1f} mm, Ĥ {1e3 * f.cube_height:.1f} mm; {f.message}",
        flush=True,
    )


def run_serial(seeds: list[int], per_seed: int) -> list[TaskRecord]:
    """Every seed's tasks in this process, the first task of the first seed solved once
    beforehand (cold start, not recorded)."""
    solver = DmpTampSolver(default_policy())
    records: list[TaskRecord] = []
    for k, seed in enumerate(seeds):
        specs = make_tasks("generalize", per_seed, seed)
        t0 = time.perf_counter()
        result = run_specs("generalize", specs, solver, seed=seed, warm_up=k == 0)
        if k == 0:
            print(f"cold start {result.settings['cold_start_s']:.1f} s", flush=True)
        report_seed(seed, result.tasks, time.perf_counter() - t0)
        records.extend(result.tasks)
    return records


def report_seed(seed: int, tasks: Sequence[TaskRecord], wall: float) -> None:
    """One seed's line (tasks reaching their goal, wall time), then its retries and failures."""
    ok = sum(t.result.ok for t in tasks)
    print(f"seed {seed}: {ok}/{len(tasks)} in {wall:.1f} s", flush=True)
    for t in tasks:
        print_retries(t)
        if not t.result.ok:
            print_failure(failure(t))


def run_distributed(seeds: list[int], per_seed: int, workers: int) -> list[TaskRecord]:
    """The same tasks on a local Ray of ``workers`` processes (dmptamp.bench.distributed): one
    Ray task per task, each worker warmed up once; the records equal the serial run's but for
    the timings."""
    from dmptamp.bench.compare_records import SystemSpec
    from dmptamp.bench.distributed import Cluster, ray_session, run_specs_distributed

    system = SystemSpec("dmptamp", "dmptamp", 0)
    records: list[TaskRecord] = []
    with ray_session(Cluster(workers)) as session:
        print(f"Ray started in {session.start_s:.1f} s ({workers} workers)", flush=True)
        for seed in seeds:
            t0 = time.perf_counter()
            specs = make_tasks("generalize", per_seed, seed)
            result = run_specs_distributed(
                "generalize", specs, system, session.cluster, seed=seed, session=session
            )
            report_seed(seed, result.tasks, time.perf_counter() - t0)
            records.extend(result.tasks)
    return records


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=parse_seeds, default=parse_seeds("0-24"))
    parser.add_argument("--tasks-per-seed", type=int, default=20)
    parser.add_argument("--workers", type=int, default=1, help="processes (needs Ray; default 1)")
    args = parser.parse_args()
    if args.tasks_per_seed < 1:
        parser.error(f"--tasks-per-seed must be >= 1, got {args.tasks_per_seed}")
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    n = len(args.seeds) * args.tasks_per_seed
    print(f"generalize: {len(args.seeds)} seeds x {args.tasks_per_seed} tasks = {n}", flush=True)
    t0 = time.perf_counter()
    records = (
        run_serial(args.seeds, args.tasks_per_seed)
        if args.workers == 1
        else run_distributed(args.seeds, args.tasks_per_seed, args.workers)
    )
    wall = time.perf_counter() - t0
    failures = [failure(t) for t in records if not t.result.ok]
    actions = [a for t in records for a in t.result.actions]
    print()
    print(f"failures by class ({len(failures)}):")
    for cls, count in Counter(f.cls for f in failures).most_common():
        status, kind, mstatus, pair = cls
        print(f"  {count:4d}  {status} / {kind or '-'} {mstatus or '-'} / {pair or '-'}")
    print(f"tasks:     {len(records)}")
    print(f"succeeded: {sum(t.result.ok for t in records)}")
    print(
        f"actions at the first attempt: {sum(a.first_attempt_success for a in actions)}/"
        f"{len(actions)}"
    )
    print(f"wall time: {wall:.1f} s (cold start included)")
    print(f"median task time: {1e3 * float(np.median([t.wall_s for t in records])):.0f} ms")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
