"""Recovery from injected faults over several seeds: what one seed's run cannot tell.

Runs ``dmptamp run --experiment standard --tasks N --seed S --faults push,slip,block,noise``
(default rates, 1 mm observation noise, fault seed 0, mixed per task with the task's seed)
for each seed, in this process, and prints per seed and in all: faults injected by kind, how
many of the state-changing ones (push, slip, block) the task recovered from (it reached its
goal), silent tasks (reported a success but the real final state is not the goal — must be 0),
and every task that did not reach its goal with the executive's reason. Writes the figures to
``out/bench/faults.json`` (atomically; ``make figures`` puts them into the README).

Usage: ``.venv/bin/python benchmarks/bench_faults.py [--seeds 0-4] [--tasks 20] [--out F]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from dmptamp.bench.experiments import make_tasks, run_specs
from dmptamp.io import write_json
from dmptamp.policy import default_policy
from dmptamp.sim.faults import FaultConfig
from dmptamp.tamp import DmpTampSolver

KINDS = ("push", "slip", "block")


def seeds_of(text: str) -> list[int]:
    """``"0-4"`` or ``"0,3,7"`` as a list of seeds."""
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-", 1))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",") if x]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-4", help="seeds, e.g. 0-4 or 0,3,7 (default 0-4)")
    parser.add_argument("--tasks", type=int, default=20, help="tasks per seed (default 20)")
    parser.add_argument("--out", type=Path, default=Path("out/bench/faults.json"))
    args = parser.parse_args(argv)
    policy = default_policy()
    totals = {"injected": 0, "recovered": 0, "silent": 0, "tasks": 0, "reached": 0}
    failures: list[str] = []
    header = f"{'seed':>4} {'tasks':>7} {'faults':>6} {'push/slip/block':>16} {'recovered':>10}"
    print(header, "silent")
    for seed in seeds_of(args.seeds):
        faults = FaultConfig.parse("push,slip,block,noise")  # fault seed 0, as the CLI's
        t0 = time.perf_counter()
        result = run_specs(
            "standard with faults",
            make_tasks("standard", args.tasks, seed),
            DmpTampSolver(policy),
            seed=seed,
            faults=faults,
            warm_up=seed == seeds_of(args.seeds)[0],
        )
        wall = time.perf_counter() - t0
        by_kind = result.summary["faults"]["by_kind"]
        injected = sum(by_kind.get(k, {}).get("injected", 0) for k in KINDS)
        recovered = sum(by_kind.get(k, {}).get("recovered", 0) for k in KINDS)
        silent = result.summary["faults"]["silent"]
        reached = sum(bool(t.goal_reached) for t in result.tasks)
        totals["injected"] += injected
        totals["recovered"] += recovered
        totals["silent"] += silent
        totals["tasks"] += len(result.tasks)
        totals["reached"] += reached
        print(
            f"{seed:>4} {reached:>3}/{len(result.tasks):<3} "
            f"{result.summary['faults']['injected']:>6} {injected:>16} {recovered:>10} "
            f"{silent:>6}   ({wall:.0f} s)"
        )
        for t in result.tasks:
            if not t.goal_reached:
                failures.append(f"seed {seed} {t.spec.task.name}: {t.result.message}")
    rate = totals["recovered"] / totals["injected"] if totals["injected"] else float("nan")
    print(
        f"all: {totals['reached']}/{totals['tasks']} tasks reached their goal; push/slip/block "
        f"{totals['recovered']}/{totals['injected']} recovered ({100 * rate:.1f} %); "
        f"silent {totals['silent']}"
    )
    for line in failures:
        print("  not reached:", line)
    command = f"benchmarks/bench_faults.py --seeds {args.seeds} --tasks {args.tasks}"
    write_json(args.out, {"command": command, **totals, "not_reached": failures})
    print(f"written: {args.out}")
    return 0 if totals["silent"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
