"""``dmptamp ablate``: every shape source on the same tasks (design.md §8.6).

Writes ``DIR/ablation.json`` (one row per source: tasks and actions that succeeded, at the first
attempt, shape fallbacks, and the path metrics as ``{median, max, min}``), ``DIR/ablation.png``
and each source's ``DIR/<source>/results.json``, atomically into ``--out``. Exit code 0 when
every source's every task reached its goal, 1 otherwise (the results are written either way),
2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dmptamp.commands import add_config_arguments
from dmptamp.commands.run import (
    add_distributed_arguments,
    add_timing_arguments,
    cluster,
    load_policy,
    progress_bar,
    system_spec,
    tamp_config,
)
from dmptamp.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``dmptamp ablate``."""
    from dmptamp.tamp.shapes import SHAPE_SOURCES

    parser.add_argument(
        "--experiment",
        default="mixed",
        choices=["standard", "generalize", "mixed"],
        help="experiment the tasks come from (default: mixed)",
    )
    parser.add_argument("--tasks", type=int, default=10, help="tasks per source (default: 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the task list (default: 0)")
    parser.add_argument(
        "--shapes",
        default=",".join(SHAPE_SOURCES),
        help=f"comma list of shape sources (default: all: {','.join(SHAPE_SOURCES)})",
    )
    parser.add_argument(
        "--policy", type=Path, default=None, help="policy dir (default: the cached default policy)"
    )
    parser.add_argument("--out", type=Path, default=None, help="output dir (out/ablate-<exp>)")
    parser.add_argument(
        "--mode",
        default="satisficing",
        choices=["satisficing", "optimal"],
        help="task-planning mode (default: satisficing)",
    )
    add_timing_arguments(parser)
    add_config_arguments(parser, "TampConfig", "executive.max_attempts=3")
    add_distributed_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_sources(text: str) -> list[str]:
    """The sources of ``--shapes``, checked (unique, registered, at least one)."""
    from dmptamp.tamp.shapes import SHAPE_SOURCES

    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in SHAPE_SOURCES]
    if unknown or not names or len(set(names)) != len(names):
        raise InputError(
            f"--shapes {text!r}: give distinct names from {', '.join(SHAPE_SOURCES)}"
            + (f" (unknown: {', '.join(unknown)})" if unknown else "")
        )
    return names


def run(args: argparse.Namespace) -> int:
    """Run every source and write ablation.json, ablation.png and the results."""
    from dmptamp.bench.ablation import ablation_config, run_ablation, write_ablation
    from dmptamp.commands.warmup import announce_cold_start
    from dmptamp.config import to_dict
    from dmptamp.io import atomic_directory
    from dmptamp.tamp import DmpTampSolver
    from dmptamp.tamp.shapes import make_shape_source

    if args.tasks < 1:
        raise InputError(f"--tasks must be >= 1, got {args.tasks}")
    sources = parse_sources(args.shapes)
    args.shapes = None  # the sources are set one by one below, not by tamp_config
    config = tamp_config(args)
    engine = cluster(args)
    policy = load_policy(args.policy)
    solvers: list[tuple[str, Any]] = []
    for name in sources:
        cfg = ablation_config(config, name)
        shapes = make_shape_source(name, policy, policy_dir=args.policy)
        solver = DmpTampSolver(policy, mode=args.mode, config=cfg, shapes=shapes)
        # distributed: each worker builds the same solver from its description
        solvers.append((name, solver if engine is None else system_spec(args, cfg, solver.name)))
    out = args.out if args.out is not None else Path("out") / f"ablate-{args.experiment}"
    announce_cold_start()
    bar, advance = progress_bar(len(sources) * args.tasks, args.experiment, not args.no_progress)
    with atomic_directory(out) as staging:
        try:
            ablation = run_ablation(
                args.experiment,
                args.tasks,
                args.seed,
                solvers,
                settings={
                    "mode": args.mode,
                    "policy": str(args.policy) if args.policy else "default",
                    "config": to_dict(config),
                },
                progress=lambda _name, i, record: advance(i, record),
                cluster=engine,
            )
        finally:
            bar.close()
        write_ablation(ablation, staging)
    print(f"{'shapes':<12} tasks  first-attempt  fallbacks  robot time [s]  peak [cm]")
    for row in ablation.rows:
        robot = row.metrics["robot_time_s"].median
        peak = row.metrics["peak_height_m"].median
        print(
            f"{row.shapes:<12} {row.tasks_succeeded:>2}/{row.tasks:<2} "
            f"{row.first_attempt_success:>6}/{row.actions:<6} {row.shape_fallbacks:>9}  "
            f"{robot if robot is not None else float('nan'):>14.2f}  "
            f"{100 * peak if peak is not None else float('nan'):>9.1f}"
        )
    if engine is not None and ablation.results:
        d = ablation.results[0].settings["distributed"]
        print(f"ray: {d['workers']} workers ({d['address']}), start-up {d['ray_start_s']:.1f} s")
    print(f"ablation: {out / 'ablation.json'}")
    failed = [r.shapes for r in ablation.rows if r.tasks_succeeded < r.tasks]
    if failed:
        print(f"tasks failed with: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0
