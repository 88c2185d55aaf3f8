"""``dmptamp run``: an experiment (design.md §9 and dmptamp's own), or one task file, in MuJoCo.

Writes ``DIR/results.json`` (summary + per-task, per-action records) and ``DIR/report.html`` with
its figures (and with ``--video`` an MP4 of the first task) atomically into ``--out``. Exit code 0
when every task reached its goal, 1 when one did not (no plan, or an action failed within its
retries; the results are written either way), 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dmptamp.commands import add_config_arguments
from dmptamp.errors import InputError

if TYPE_CHECKING:
    from dmptamp.bench.experiments import TaskRecord


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``dmptamp run``."""
    parser.add_argument(
        "--experiment",
        default="standard",
        choices=["standard", "generalize", "mixed"],
        help="design.md §9 experiment (default: standard)",
    )
    parser.add_argument("--tasks", type=int, default=20, help="number of tasks (default: 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the task list (default: 0)")
    parser.add_argument(
        "--policy", type=Path, default=None, help="policy dir (default: the cached default policy)"
    )
    parser.add_argument("--task", type=Path, default=None, help="run one user task file (TOML)")
    parser.add_argument("--out", type=Path, default=None, help="output dir (out/run-<experiment>)")
    parser.add_argument("--video", action="store_true", help="record an MP4 of the first task")
    parser.add_argument(
        "--mode",
        default="satisficing",
        choices=["satisficing", "optimal"],
        help="task-planning mode (default: satisficing)",
    )
    add_timing_arguments(parser)
    add_shapes_argument(parser)
    parser.add_argument(
        "--faults",
        default="",
        help="inject faults: a comma list of push, slip, block, noise, knock (default: none)",
    )
    parser.add_argument(
        "--fault-rate",
        type=float,
        default=None,
        help="probability per movement of each enabled push/slip/block/knock (default 0.05)",
    )
    parser.add_argument(
        "--noise-mm", type=float, default=None, help="σ of the observation noise [mm] (default 1)"
    )
    parser.add_argument("--fault-seed", type=int, default=0, help="seed of the faults (default 0)")
    add_config_arguments(parser, "TampConfig", "executive.max_attempts=3")
    add_distributed_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_distributed_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` and ``--address ADDR``: solve the tasks on Ray (docs/distributed.md)."""
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="solve the tasks on N Ray workers: a local Ray of N CPUs, or with --address at "
        "most N tasks at once (default: serially in this process; docs/distributed.md)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="join the Ray cluster at ADDR (HEAD:6379) instead of starting a local one",
    )


def cluster(args: argparse.Namespace) -> Any:
    """The :class:`~dmptamp.bench.distributed.Cluster` of ``--workers``/``--address``, or None
    (the serial run; Ray is not imported)."""
    from dmptamp.bench.distributed import cluster_of

    return cluster_of(args.workers, args.address)


def system_spec(args: argparse.Namespace, config: Any, name: str | None = None) -> Any:
    """The picklable description of the solver ``--mode``, ``config`` and ``--policy`` give
    (a worker builds it: :func:`dmptamp.bench.compare.build_solver`)."""
    from dmptamp.bench.compare_records import SystemSpec

    default = "dmptamp" if args.mode == "satisficing" else "dmptamp-optimal"
    where = None if args.policy is None else str(Path(args.policy).resolve())
    return SystemSpec(name or default, "dmptamp", 0, mode=args.mode, tamp=config, policy_dir=where)


def load_policy(path: Path | None) -> Any:
    """The policy at ``path``, or the cached default one (trained first if there is none)."""
    from dmptamp.policy import ShapePolicy, default_policy

    if path is None:
        return default_policy()
    return ShapePolicy.load(path)


def training_note(path: Path | None) -> str | None:
    """One line on the policy's offline training time (its ``train.json``), beside the thesis's."""
    from dmptamp.policy.default import cache_dir

    train = (path if path is not None else cache_dir()) / "train.json"
    try:
        seconds = json.loads(train.read_text(encoding="utf-8"))["seconds"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    parts = ", ".join(
        f"{k} {float(seconds[k]):.2f} s" for k in ("demonstration", "pi2", "policy") if k in seconds
    )
    return (
        f"offline training of the policy: {float(seconds['total']):.1f} s ({parts}); "
        "thesis Table 3.3: 520 s (demonstration 0.02 s, PI² 241 s, network 279 s)"
    )


def add_timing_arguments(parser: argparse.ArgumentParser) -> None:
    """``--timing`` and ``--move-duration`` (``run`` and ``demo``)."""
    parser.add_argument(
        "--timing",
        choices=["optimal", "fixed"],
        default=None,
        help="time each movement time-optimally under the UR5e's joint limits (default) or run "
        "every movement for --move-duration",
    )
    parser.add_argument(
        "--move-duration",
        type=float,
        default=None,
        help="simulated seconds per movement with --timing fixed (default 2.0)",
    )


def add_shapes_argument(parser: argparse.ArgumentParser) -> None:
    """``--shapes NAME``: where the movements' weights come from."""
    from dmptamp.tamp.shapes import SHAPE_SOURCES

    parser.add_argument(
        "--shapes",
        choices=SHAPE_SOURCES,
        default=None,
        help="shape source (default: policy, the network + correction; docs/shapes.md)",
    )


def shape_source(args: argparse.Namespace, policy: Any, config: Any) -> Any:
    """The shape source of ``config.executive.shapes`` for ``policy`` (from ``--policy``)."""
    from dmptamp.tamp.shapes import make_shape_source

    return make_shape_source(config.executive.shapes, policy, policy_dir=args.policy)


def timing_overrides(args: argparse.Namespace) -> list[str]:
    """The ``--set`` overrides that ``--timing``, ``--move-duration`` and ``--shapes`` stand
    for."""
    out = []
    if args.move_duration is not None:
        if args.move_duration <= 0:
            raise InputError(f"--move-duration must be > 0, got {args.move_duration}")
        out.append(f"executive.move_duration={args.move_duration}")
    if args.timing is not None:
        out.append(f"executive.timing={args.timing}")
    if getattr(args, "shapes", None) is not None:
        out.append(f"executive.shapes={args.shapes}")
    return out


def fault_config(args: argparse.Namespace) -> Any:
    """The faults of ``--faults``, ``--fault-rate``, ``--noise-mm``, ``--fault-seed`` (or None)."""
    from dmptamp.errors import ConfigError
    from dmptamp.sim.faults import FaultConfig

    if not args.faults:
        return None
    kw: dict[str, Any] = {"seed": args.fault_seed}
    if args.fault_rate is not None:
        kw |= dict.fromkeys(("push_rate", "slip_rate", "block_rate", "knock_rate"), args.fault_rate)
    if args.noise_mm is not None:
        kw["noise_mm"] = args.noise_mm
    try:
        return FaultConfig.parse(args.faults, **kw)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


def tamp_config(args: argparse.Namespace) -> Any:
    """The executive config from ``--config``, ``--set``, ``--timing`` and ``--move-duration``."""
    from dmptamp.config import load_config
    from dmptamp.tamp.config import TampConfig

    return load_config(TampConfig, args.config, [*args.overrides, *timing_overrides(args)])


def progress_bar(total: int, label: str, enabled: bool = True) -> Any:
    """A tqdm bar on stderr and a callback advancing it with each task's status."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit="task", file=sys.stderr, disable=not enabled)

    def advance(_i: int, record: TaskRecord) -> None:
        bar.set_postfix_str(f"{record.name} {record.result.status.value}")
        bar.update(1)

    return bar, advance


def run(args: argparse.Namespace) -> int:
    """Run the experiment and write results.json and report.html."""
    from dmptamp.bench.experiments import make_tasks, run_specs, task_file_spec
    from dmptamp.commands.warmup import announce_cold_start
    from dmptamp.config import to_dict
    from dmptamp.io import atomic_directory, write_json
    from dmptamp.report.html import write_report
    from dmptamp.tamp import DmpTampSolver

    if args.tasks < 1:
        raise InputError(f"--tasks must be >= 1, got {args.tasks}")
    config = tamp_config(args)
    faults = fault_config(args)
    engine = cluster(args)
    if args.task is not None:
        specs = [task_file_spec(args.task, args.seed)]
        experiment = f"task-{args.task.stem}"
    else:
        specs = make_tasks(args.experiment, args.tasks, args.seed)
        experiment = args.experiment
    out = args.out if args.out is not None else Path("out") / f"run-{experiment}"
    policy = load_policy(args.policy)
    shapes = shape_source(args, policy, config)
    solver = DmpTampSolver(policy, mode=args.mode, config=config, shapes=shapes)
    announce_cold_start()
    bar, advance = progress_bar(len(specs), experiment, not args.no_progress)
    with atomic_directory(out) as staging:
        video = staging / "video.mp4" if args.video else None
        settings = {
            "n_tasks": len(specs),
            "mode": args.mode,
            "policy": str(args.policy) if args.policy else "default",
            "config": to_dict(config),
        }
        try:
            if engine is not None:
                from dmptamp.bench.distributed import run_specs_distributed

                result = run_specs_distributed(
                    experiment, specs, system_spec(args, config), engine, seed=args.seed,
                    video_path=video, progress=advance, settings=settings, faults=faults,
                )  # fmt: skip
            else:
                result = run_specs(
                    experiment, specs, solver, seed=args.seed, video_path=video,
                    progress=advance, settings=settings, faults=faults,
                )  # fmt: skip
        finally:
            bar.close()
        results = result.to_dict()
        write_json(staging / "results.json", results)
        note = training_note(args.policy)
        write_report(
            staging,
            [results],
            title=f"dmptamp run: {experiment}",
            video="video.mp4" if video is not None and video.exists() else None,
            notes=[note] if note else [],
        )
    s = results["summary"]
    print(
        f"{experiment}: {s['tasks_succeeded']}/{s['tasks']} tasks, "
        f"{s['first_attempt_success']}/{s['actions']} actions at the first attempt; "
        f"online compute per task median {1e3 * (s['online_compute_s']['median'] or 0):.1f} ms, "
        f"task planning median {1e3 * (s['task_planning_s']['median'] or 0):.1f} ms"
    )
    if faults is not None:
        f = s["faults"]
        print(
            f"faults: {f['injected']} injected, {f['detected']} detected, "
            f"{f['recovered']} recovered, {f['silent']} silent"
        )
    if engine is not None:
        d = results["settings"]["distributed"]
        print(f"ray: {d['workers']} workers ({d['address']}), start-up {d['ray_start_s']:.1f} s")
    print(f"results: {out / 'results.json'}")
    print(f"report:  {out / 'report.html'}")
    failed = [t for t in results["tasks"] if t["status"] != "success"]
    for t in failed:
        print(f"{t['name']}: {t['status']}: {t['message']}", file=sys.stderr)
    return 1 if failed else 0
