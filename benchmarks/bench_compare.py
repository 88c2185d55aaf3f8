"""dmptamp against the baselines: online time, robot time and path length per task.

Runs the comparison (default: plan lengths 3, 5, 8; one seed each; every row of
``dmptamp compare`` on the same scenes, checker and machine) and prints per system and plan
length the online total and its parts, robot time and TCP path length, the baselines' SMT checks
and motion queries, where the IDTMP-style baseline's time goes, and the ratios of every
baseline's online total over each dmptamp row's. Then the targets (issue 11):

* ``classical`` / ``dmptamp`` >= 100x at 8 moves, measured, and as it would be if dmptamp's
  online compute per action were ``--per-action-ms`` (0.2 ms: the goal of the work on dmptamp's
  per-action cost) on top of its measured task-planning time;
* dmptamp's median robot time per task <= the classical row's at every plan length.

Then the SMT task layer alone for plan lengths 3..8 (no simulator; encode and check apart; the
old encoding against the new: ``benchmarks/bench_smt.py``).

Usage: ``.venv/bin/python benchmarks/bench_compare.py [--lengths 3,5,8] [--seeds 1]
[--timing optimal|fixed] [--per-action-ms 0.2] [--smt-lengths 3-8] [--from compare.json]``
(``--from``: read a ``dmptamp compare`` run's ``compare.json`` instead of running one, and skip
the SMT part).
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np

from dmptamp.baselines.idtmp.config import IdtmpConfig
from dmptamp.baselines.idtmp.smt import SmtEncodingCache, SmtTaskPlanner
from dmptamp.bench.compare import parse_plan_lengths, run_comparison
from dmptamp.io import read_json
from dmptamp.symbolic import task_with_plan_length


def smt_alone(lengths: tuple[int, ...], n_seeds: int) -> None:
    """The baseline's SMT layer as the comparison runs it (first plan, no motion).

    ``IdtmpConfig``'s defaults: invariants on, the step template kept between tasks (built once
    here before the timed tasks, as the comparison's cold start does). The old encoding against
    the new one: ``benchmarks/bench_smt.py``.
    """
    cfg = IdtmpConfig()
    cache = SmtEncodingCache()
    SmtTaskPlanner(task_with_plan_length(np.random.default_rng(0), 2), invariants=True, cache=cache)
    print("\nSMT task layer alone (first plan; the baseline's settings; medians) [s]:")
    print(
        f"{'len':>4} {'total':>8} {'min':>8} {'max':>8} {'encode':>8} {'push':>8} {'check':>8} "
        f"{'checks':>7}"
    )
    for n in lengths:
        times, encodes, pushes, checks_s, checks = [], [], [], [], []
        for i in range(n_seeds):
            task = task_with_plan_length(np.random.default_rng([7, n, i]), n)
            planner = SmtTaskPlanner(
                task, seed=i, invariants=cfg.invariants, encoding=cfg.smt_encoding, cache=cache
            )
            plan = planner.next_plan(time.perf_counter() + 60.0)
            times.append(planner.task_s)
            encodes.append(planner.encode_s)
            pushes.append(planner.push_s)
            checks_s.append(planner.check_s)
            checks.append(planner.n_checks)
            assert len(plan.actions) == n, (n, len(plan.actions))
        print(
            f"{n:>4} {np.median(times):>8.3f} {min(times):>8.3f} {max(times):>8.3f} "
            f"{np.median(encodes):>8.3f} {np.median(pushes):>8.3f} {np.median(checks_s):>8.3f} "
            f"{int(np.median(checks)):>7}"
        )


def targets(result: dict, per_action_s: float) -> None:  # type: ignore[type-arg]
    """The issue's targets, measured within this run."""
    rows = {(r["system"], r["plan_length"]): r for r in result["rows"]}
    tasks = result["tasks"]
    ms = 1e3 * per_action_s
    print(f"\ntargets (medians; projected: dmptamp's task planning + {ms:g} ms per action):")
    for n in sorted({r["plan_length"] for r in result["rows"]}):
        ours, classical = rows.get(("dmptamp", n)), rows.get(("classical", n))
        if ours is None or classical is None:
            continue
        ours_tasks = [t for t in tasks if t["system"] == "dmptamp" and t["plan_length"] == n]
        actions = float(np.median([t["executed_plan_length"] for t in ours_tasks]))
        projected = ours["task_s"]["median"] + actions * per_action_s
        ratio = classical["total_s"]["median"] / ours["total_s"]["median"]
        robot_ok = (ours["robot_time_s"]["median"] or 0.0) <= (
            classical["robot_time_s"]["median"] or float("inf")
        )
        print(
            f"  len {n:>2}: classical / dmptamp {ratio:.0f}x measured "
            f"(dmptamp {1e3 * ours['total_s']['median']:.1f} ms, task planning "
            f"{1e3 * ours['task_s']['median']:.2f} ms, {actions:g} actions), "
            f"{classical['total_s']['median'] / projected:.0f}x projected "
            f"({1e3 * projected:.2f} ms); {'>= 100x' if ratio >= 100 else '< 100x'} measured; "
            f"robot time dmptamp {ours['robot_time_s']['median']:.2f} s vs classical "
            f"{classical['robot_time_s']['median']:.2f} s ({'met' if robot_ok else 'NOT met'})"
        )


def _two(value: float | None) -> str:
    """Two decimals, or "–" for a statistic with no value (no task reached its goal)."""
    return "–" if value is None else f"{value:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lengths", default="3,5,8")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--timing", choices=("optimal", "fixed"), default="optimal")
    parser.add_argument("--per-action-ms", type=float, default=0.2)
    parser.add_argument("--smt-lengths", default="3-8")
    parser.add_argument("--from", dest="source", type=Path, default=None, help="a compare.json")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    if args.source is not None:
        result = read_json(args.source)
        st = result["settings"]
        print(f"comparison read from {args.source}: plan lengths {st['plan_lengths']}, "
              f"{st['seeds']} seed(s), timing {st.get('timing', 'optimal')}")  # fmt: skip
    else:
        t0 = time.perf_counter()
        result = run_comparison(
            parse_plan_lengths(args.lengths), args.seeds, timing=args.timing
        ).to_dict()
        wall = time.perf_counter() - t0
        print(f"comparison: {args.lengths}, {args.seeds} seed(s), timing {args.timing}; "
              f"wall {wall:.1f} s")  # fmt: skip
    print(
        f"{'system':<16} {'len':>3} {'ok':>5} {'total med':>10} {'task':>9} {'motion':>9} "
        f"{'integr.':>9} {'robot s':>8} {'TCP m':>6} {'smt':>5} {'rrt':>5}"
    )
    for r in result["rows"]:
        smt = r.get("smt_checks", {}).get("median")
        rrt = r.get("motion_queries", {}).get("median")
        print(
            f"{r['system']:<16} {r['plan_length']:>3} {100 * r['success_rate']:>4.0f}% "
            f"{r['total_s']['median']:>10.4f} {r['task_s']['median']:>9.4f} "
            f"{r['motion_s']['median']:>9.4f} {r['integration_s']['median']:>9.4f} "
            f"{_two(r['robot_time_s']['median']):>8} {_two(r['tcp_path_length_m']['median']):>6} "
            f"{'' if smt is None else int(smt):>5} {'' if rrt is None else int(rrt):>5}"
        )
    print("\nwhere the IDTMP-style baseline's online time goes (share of the median total):")
    for r in result["rows"]:
        if r["system"] == "idtmp" and r["total_s"]["median"]:
            total = r["total_s"]["median"]
            parts = {k: r[k]["median"] / total for k in ("task_s", "motion_s", "integration_s")}
            split = ""
            encode, check = r["encode_s"]["median"], r["search_s"]["median"]
            if encode is not None and check is not None:
                push = r["task_s"]["median"] - encode - check
                split = (
                    f" (task: encode {encode:.3f} s, Z3 push/pop {push:.3f} s, check {check:.3f} s)"
                )
            print(
                f"  len {r['plan_length']:>2}: "
                + ", ".join(f"{k[:-2]} {100 * v:.0f} %" for k, v in parts.items())
                + split
            )
    print("\nratios (a baseline's median online total / a dmptamp row's):")
    for entry in result["ratios"]:
        print(
            f"  len {entry['plan_length']:>2}: "
            + ", ".join(
                f"{k.replace('_over_', ' / ')} {v:.0f}x"
                for k, v in entry.items()
                if k != "plan_length"
            )
        )
    targets(result, args.per_action_ms / 1e3)
    print(f"\ncold start (first solve, s): {result['cold_start']}")
    print(f"dmptamp offline training: {result['training']}")
    if args.source is None:
        smt_alone(parse_plan_lengths(args.smt_lengths), 2)


if __name__ == "__main__":
    main()
