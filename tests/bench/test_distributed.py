"""Ray as the distributed engine: the same records as the serial run, no task lost with a worker,
Ray never imported by the serial path, clear errors for bad settings (docs/distributed.md).

One local Ray of 2 workers serves the module (starting one costs seconds); its workers build and
warm up their solvers once.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from dmptamp.bench.compare import build_solver
from dmptamp.bench.compare_records import SystemSpec
from dmptamp.bench.distributed import (
    Cluster,
    DistributedError,
    Session,
    cluster_of,
    experiment_task,
    ray_session,
    run_specs_distributed,
)
from dmptamp.bench.experiments import ExperimentResult, make_tasks, run_specs
from dmptamp.cli import main
from dmptamp.errors import InputError
from dmptamp.tamp.config import TampConfig
from dmptamp.tamp.records import SolveStatus

#: Wall-clock figures of results.json (they differ between runs); everything else must not.
WALL_CLOCK = {
    "task_planning_s",
    "search_s",
    "online_compute_s",
    "motion_s",
    "integration_s",
    "execution_s",
    "timing_s",
    "wall_s",
    "stages_s",
    "online_s",
    "online_compute_per_action_s",
}
N_TASKS, SEED = 3, 3


def _without_wall_clock(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _without_wall_clock(v) for k, v in data.items() if k not in WALL_CLOCK}
    if isinstance(data, list):
        return [_without_wall_clock(v) for v in data]
    return data


@pytest.fixture(scope="module")
def system(policy_dir: Path) -> SystemSpec:
    return SystemSpec("dmptamp", "dmptamp", 0, tamp=TampConfig(), policy_dir=str(policy_dir))


@pytest.fixture(scope="module")
def serial(system: SystemSpec) -> ExperimentResult:
    return run_specs("standard", make_tasks("standard", N_TASKS, SEED), build_solver(system))


@pytest.fixture(scope="module")
def session() -> Iterator[Session]:
    pytest.importorskip("ray")
    with ray_session(Cluster(workers=2)) as s:
        yield s


def _dies_once(marker: Path, task: str) -> Any:
    """A Ray task that kills its own worker process the first time it meets ``task`` (a
    closure, so it travels to the workers by value)."""

    def fn(*args: Any) -> Any:
        if args[2].task.name == task and not marker.exists():
            marker.touch()
            os._exit(1)
        return experiment_task(*args)

    return fn


def _always_dies(task: str) -> Any:
    def fn(*args: Any) -> Any:
        if args[2].task.name == task:
            os._exit(1)
        return experiment_task(*args)

    return fn


def _run(system: SystemSpec, session: Session, **kw: Any) -> ExperimentResult:
    """The N_TASKS standard tasks of SEED on ``session``'s cluster."""
    return run_specs_distributed(
        "standard",
        make_tasks("standard", N_TASKS, SEED),
        system,
        session.cluster,
        seed=SEED,
        session=session,
        **kw,
    )


def test_two_workers_give_the_serial_records(
    system: SystemSpec, serial: ExperimentResult, session: Session
) -> None:
    seen: list[int] = []
    result = _run(system, session, progress=lambda i, _record: seen.append(i))
    assert sorted(seen) == list(range(N_TASKS))
    assert [t.name for t in result.tasks] == [t.name for t in serial.tasks]
    for mine, theirs in zip(result.tasks, serial.tasks, strict=True):
        assert mine.result.status is theirs.result.status
        assert mine.result.plan == theirs.result.plan
        assert [m.inputs for m in mine.result.movements()] == [
            m.inputs for m in theirs.result.movements()
        ]
        assert dict(mine.result.counters) == dict(theirs.result.counters)
        assert _without_wall_clock(mine.to_dict()) == _without_wall_clock(theirs.to_dict())
    assert _without_wall_clock(result.summary) == _without_wall_clock(serial.summary)
    engine = result.settings["distributed"]
    assert engine["engine"] == "ray" and engine["workers"] == 2
    assert result.settings["cold_start_s"] > 0  # each worker warmed up before its first task
    assert 1 <= len(result.settings["cold_start_s_workers"]) <= 2


def test_a_killed_worker_loses_no_task(
    system: SystemSpec, serial: ExperimentResult, session: Session, tmp_path: Path
) -> None:
    marker = tmp_path / "died"
    result = _run(system, session, task_fn=_dies_once(marker, "task01"))
    assert marker.exists()  # the worker did die once
    assert [t.result.status for t in result.tasks] == [t.result.status for t in serial.tasks]
    assert [t.result.plan for t in result.tasks] == [t.result.plan for t in serial.tasks]


def test_a_task_lost_on_every_attempt_is_reported_and_the_rest_kept(
    system: SystemSpec, serial: ExperimentResult, session: Session
) -> None:
    no_retry = dataclasses.replace(session, cluster=Cluster(workers=2, max_retries=0))
    result = _run(system, no_retry, task_fn=_always_dies("task01"))
    lost = result.tasks[1]
    assert lost.result.status is SolveStatus.WORKER_LOST
    assert "worker lost on 1 attempt" in lost.result.message
    assert lost.to_dict()["status"] == "worker_lost"
    for i in (0, 2):
        assert result.tasks[i].result.plan == serial.tasks[i].result.plan
    assert result.summary["tasks_succeeded"] == serial.summary["tasks_succeeded"] - 1


def test_the_serial_run_does_not_import_ray(policy_dir: Path, tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from dmptamp.cli import main\n"
        f"code = main(['run', '--tasks', '1', '--seed', '3', '--policy', {str(policy_dir)!r}, "
        f"'--out', {str(tmp_path / 'out')!r}, '--no-progress'])\n"
        "assert 'ray' not in sys.modules, 'the serial run imported ray'\n"
        "sys.exit(code)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "out" / "results.json").is_file()


@pytest.mark.parametrize("command", ["run", "ablate", "compare"])
def test_workers_below_one_is_an_input_error(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([command, "--workers", "0", "--out", str(tmp_path / "out")]) == 2
    assert "--workers must be >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_missing_ray_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a)
    )
    with pytest.raises(InputError, match=r"pip install 'dmptamp\[distributed\]'"):
        cluster_of(2, None)
    with pytest.raises(DistributedError, match="--address"):
        cluster_of(None, "HEAD:6379")
    assert cluster_of(None, None) is None  # the serial run does not look for Ray at all


def test_the_comparison_on_two_workers_gives_the_serial_records(
    system: SystemSpec, session: Session
) -> None:
    from dmptamp.bench.compare import run_comparison

    def run(cluster: Cluster | None) -> Any:
        return run_comparison((3,), 2, seed=SEED, systems=(system,), cluster=cluster)

    serial, dist = run(None), run(session.cluster)  # the module's Ray serves the comparison
    assert [r.task.name for r in dist.tasks] == [r.task.name for r in serial.tasks]
    for mine, theirs in zip(dist.tasks, serial.tasks, strict=True):
        assert mine.result.status is theirs.result.status
        assert mine.result.plan == theirs.result.plan
        assert mine.result.robot_time_s == theirs.result.robot_time_s
    assert dist.settings["distributed"]["workers"] == 2
    assert dist.cold_start["dmptamp"] > 0


def test_the_ablation_on_two_workers_gives_the_serial_rows(
    system: SystemSpec, session: Session
) -> None:
    from dmptamp.bench.ablation import ablation_config, run_ablation

    tamp = system.tamp or TampConfig()
    sources = [
        (name, dataclasses.replace(system, tamp=ablation_config(tamp, name)))
        for name in ("policy", "network")
    ]
    serial = run_ablation("standard", 2, SEED, sources)
    dist = run_ablation("standard", 2, SEED, sources, cluster=session.cluster)
    for mine, theirs in zip(dist.rows, serial.rows, strict=True):
        assert _without_wall_clock(mine.to_dict()) == _without_wall_clock(theirs.to_dict())
    for mine, theirs in zip(dist.results, serial.results, strict=True):
        assert [t.result.plan for t in mine.tasks] == [t.result.plan for t in theirs.tasks]
