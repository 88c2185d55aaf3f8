"""``dmptamp compare``: dmptamp and the baselines side by side (IDTMP-style, classical).

Writes ``DIR/compare.json`` (rows per system and plan length; see
:mod:`dmptamp.bench.compare`), ``DIR/compare.png`` (online compute, its components and robot time
against plan length) and ``DIR/report.html`` (the interactive page of the comparison,
:func:`dmptamp.report.compare.write_comparison`), all three swapped in together only when every
one is written, so a failed run leaves an earlier ``DIR`` as it was. Prints per row the online
compute, robot time, TCP path length and success, the ratios, and the report's path.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dmptamp.commands.run import add_distributed_arguments, cluster
from dmptamp.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's options."""
    parser.add_argument(
        "--plan-lengths", default=None, help="plan lengths in moves, e.g. 3-11 or 3,5,8 "
        "(default 3-11; --quick: 3,5,8)"
    )  # fmt: skip
    parser.add_argument("--seeds", type=int, default=None, help="tasks per plan length (5)")
    parser.add_argument(
        "--task-planning", choices=("satisficing", "optimal"), default="satisficing",
        help="dmptamp's task-planning mode (an optimal-mode row is added for satisficing)",
    )  # fmt: skip
    parser.add_argument("--out", default="out/compare", help="output directory (out/compare)")
    parser.add_argument("--quick", action="store_true", help="small run (< 3 minutes)")
    parser.add_argument("--policy", default=None, help="policy directory (default: cached)")
    parser.add_argument(
        "--time-limit", type=float, default=120.0,
        help="the baselines' online-compute limit per task [s] (120)",
    )  # fmt: skip
    parser.add_argument(
        "--timing", choices=("optimal", "fixed"), default="optimal",
        help="how every system's movements run: time-optimally under the UR5e's joint limits "
        "(default) or for a fixed duration; robot time is the time-optimal one either way",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="root seed (0)")
    add_distributed_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the comparison and write its files; print the table."""
    from dmptamp.bench.compare import ComparisonRecord, parse_plan_lengths, run_comparison
    from dmptamp.commands.warmup import announce_cold_start
    from dmptamp.report.compare import ratio_label, ratio_text, write_comparison

    lengths = parse_plan_lengths(args.plan_lengths) if args.plan_lengths else None
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out}: exists and is not a directory")
    if args.seeds is not None and args.seeds < 1:
        raise InputError(f"--seeds must be >= 1, got {args.seeds}")
    engine = cluster(args)
    policy: Any = None
    if args.policy is not None:
        from dmptamp.policy import ShapePolicy

        policy = ShapePolicy.load(args.policy)

    def progress(record: ComparisonRecord) -> None:
        print(
            f"  {record.system:<16} len {record.plan_length:>2} seed {record.seed}: "
            f"{record.result.status.value:<13} online {record.result.timing.online_s:8.3f} s, "
            f"robot {record.result.robot_time_s:6.2f} s",
            file=sys.stderr,
            flush=True,
        )

    announce_cold_start()
    result = run_comparison(
        lengths,
        args.seeds,
        task_planning=args.task_planning,
        quick=args.quick,
        seed=args.seed,
        policy=policy,
        policy_dir=args.policy,
        time_limit_s=args.time_limit,
        timing=args.timing,
        progress=progress,
        cluster=engine,
    )
    data = result.to_dict()
    report = write_comparison(args.out, data)
    print(f"{'system':<16} {'len':>3} {'success':>8} {'total med [s]':>14} {'task':>9} "
          f"{'motion':>9} {'robot [s]':>10} {'TCP [m]':>8}")  # fmt: skip
    for r in data["rows"]:
        print(
            f"{r['system']:<16} {r['plan_length']:>3} {100 * r['success_rate']:>7.0f}% "
            f"{r['total_s']['median']:>14.4f} {r['task_s']['median']:>9.4f} "
            f"{r['motion_s']['median']:>9.4f} {_median(r, 'robot_time_s'):>10} "
            f"{_median(r, 'tcp_path_length_m'):>8}"
        )
    for entry in data["ratios"]:
        parts = [
            f"{ratio_label(k)} {ratio_text(v)}" for k, v in entry.items() if k != "plan_length"
        ]
        print(f"plan length {entry['plan_length']}: " + ", ".join(parts))
    if data["training"]:
        print(f"dmptamp offline training: {data['training']['seconds']}")
    if "distributed" in data["settings"]:
        d = data["settings"]["distributed"]
        print(f"ray: {d['workers']} workers ({d['address']}), start-up {d['ray_start_s']:.1f} s")
    print(f"wrote {Path(args.out) / 'compare.json'}, compare.png and report.html")
    print(f"report: {report.resolve()}")
    return 0


def _median(row: dict[str, Any], key: str) -> str:
    """A row's median of ``key`` to 2 decimals, or "–" where no task reached its goal (robot
    time and path exist only for those)."""
    median = row[key]["median"]
    return "–" if median is None else f"{median:.2f}"
