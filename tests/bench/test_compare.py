"""The comparison's bookkeeping (plan lengths, rows, ratios, training time, systems, jobs) and
its report."""

from __future__ import annotations

import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from dmptamp.bench.compare import (
    CACHING,
    CompareError,
    ComparisonJob,
    ComparisonRecord,
    ComparisonResult,
    SystemSpec,
    comparison_jobs,
    default_systems,
    make_tasks,
    parse_plan_lengths,
    prepared_solver,
    ratios,
    read_training_time,
    solve_one,
    summarise_rows,
)
from dmptamp.io import write_json
from dmptamp.symbolic.task import PickPlace, Task
from dmptamp.tamp.records import SolveResult, SolveStatus, SolveTiming

TASK = Task(1, 2, {"cube1": (0, 0)}, {"cube1": (0, 1)}, name="t")


def _record(system: str, n: int, seed: int, total: float, status: SolveStatus) -> ComparisonRecord:
    result = SolveResult(
        status=status,
        plan=(PickPlace("cube1", (0, 0), (0, 1)),) * n,
        timing=SolveTiming(
            task_s=total / 2, motion_s=total / 4, integration_s=total / 4, execution_s=1.0
        ),
        counters={"smt_checks": n + seed, "motion_queries": 2 * n} if system == "idtmp" else {},
    )
    return ComparisonRecord(system, n, seed, TASK, result)


def _records() -> list[ComparisonRecord]:
    out = []
    for n in (3, 5):
        for seed in range(3):
            out.append(_record("dmptamp", n, seed, 0.01 * (seed + 1), SolveStatus.SUCCESS))
            out.append(_record("dmptamp-optimal", n, seed, 0.02 * (seed + 1), SolveStatus.SUCCESS))
            status = SolveStatus.TIMEOUT if (n, seed) == (5, 2) else SolveStatus.SUCCESS
            out.append(_record("idtmp", n, seed, n * (seed + 1.0), status))
            out.append(_record("classical", n, seed, 0.1 * n * (seed + 1.0), SolveStatus.SUCCESS))
    return out


@pytest.mark.parametrize(
    ("text", "expected"),
    [("3-11", tuple(range(3, 12))), ("3,5,8", (3, 5, 8)), ("4", (4,)), ("5,3-4", (3, 4, 5))],
)
def test_parse_plan_lengths(text: str, expected: tuple[int, ...]) -> None:
    assert parse_plan_lengths(text) == expected


@pytest.mark.parametrize("text", ["", "a", "5-3", "0-4", "3-13", "3--4"])
def test_parse_plan_lengths_rejects_bad_text(text: str) -> None:
    with pytest.raises(CompareError):
        parse_plan_lengths(text)


def test_rows_hold_stats_success_and_counters() -> None:
    rows = {(r["system"], r["plan_length"]): r for r in summarise_rows(_records())}
    systems = ("dmptamp", "dmptamp-optimal", "idtmp", "classical")
    assert set(rows) == {(s, n) for s in systems for n in (3, 5)}
    idtmp5 = rows[("idtmp", 5)]
    assert idtmp5["success_rate"] == pytest.approx(2 / 3)
    assert idtmp5["n_timeouts"] == 1
    assert idtmp5["total_s"] == {"median": 10.0, "min": 5.0, "max": 15.0}
    assert idtmp5["task_s"]["median"] == pytest.approx(5.0)
    assert idtmp5["smt_checks"] == {"median": 6.0, "min": 5.0, "max": 7.0}
    assert "smt_checks" not in rows[("dmptamp", 3)]
    for row in rows.values():
        for key in ("total_s", "task_s", "motion_s", "integration_s"):
            assert row[key]["min"] <= row[key]["median"] <= row[key]["max"]


def test_ratios_divide_every_baseline_by_every_dmptamp_row() -> None:
    out = {e["plan_length"]: e for e in ratios(summarise_rows(_records()))}
    assert out[3]["idtmp_over_dmptamp"] == pytest.approx(6.0 / 0.02)
    assert out[5]["idtmp_over_dmptamp"] == pytest.approx(10.0 / 0.02)
    assert out[5]["idtmp_over_dmptamp-optimal"] == pytest.approx(10.0 / 0.04)
    assert out[3]["classical_over_dmptamp"] == pytest.approx(0.6 / 0.02)
    assert out[5]["classical_over_dmptamp-optimal"] == pytest.approx(1.0 / 0.04)
    assert set(out[3]) == {
        "plan_length", "idtmp_over_dmptamp", "idtmp_over_dmptamp-optimal",
        "classical_over_dmptamp", "classical_over_dmptamp-optimal",
    }  # fmt: skip
    only = ratios(summarise_rows(_records()), baselines=["classical"], references=["dmptamp"])
    assert [set(e) for e in only] == [{"plan_length", "classical_over_dmptamp"}] * 2


def test_default_systems_are_every_row_with_one_timing_and_stable_streams() -> None:
    specs = default_systems("satisficing", 60.0, timing="fixed", policy_dir="/some/policy")
    assert [s.name for s in specs] == [
        "dmptamp", "dmptamp-optimal", "idtmp", "classical", "classical-fd",
    ]  # fmt: skip
    # the streams of the first three are the positions the solvers had before the classical rows
    assert [s.stream for s in specs] == [0, 1, 2, 3, 4]
    by = {s.name: s for s in specs}
    assert by["dmptamp"].mode == "satisficing" and by["dmptamp-optimal"].mode == "optimal"
    for name in ("dmptamp", "dmptamp-optimal"):
        assert by[name].tamp is not None and by[name].tamp.executive.timing == "fixed"
        assert by[name].policy_dir == "/some/policy"
    idtmp = by["idtmp"].idtmp
    assert idtmp is not None and idtmp.timing == "fixed" and idtmp.time_limit_s == 60.0
    for name, engine in (("classical", "auto"), ("classical-fd", "fast-downward")):
        cfg = by[name].classical
        assert cfg is not None and (cfg.engine, cfg.mode, cfg.timing) == (
            engine, "satisficing", "fixed",
        )  # fmt: skip
        assert cfg.time_limit_s == 60.0
    assert by["classical"].caching == CACHING["classical"]
    assert by["classical-fd"].caching == CACHING["classical-fd"]
    assert by["idtmp"].caching == CACHING["idtmp"] and by["dmptamp"].caching == CACHING["dmptamp"]
    optimal = {s.name: s for s in default_systems("optimal", fast_downward=False)}
    assert list(optimal) == ["dmptamp", "idtmp", "classical"]
    assert optimal["idtmp"].stream == 1 and optimal["dmptamp"].mode == "optimal"
    assert optimal["classical"].classical is not None
    assert optimal["classical"].classical.mode == "optimal"


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"kind": "tmkit"}, "system kind"), ({"mode": "greedy"}, "task-planning mode")],
)
def test_bad_system_specs_are_rejected(kwargs: dict, needle: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(CompareError, match=needle):
        SystemSpec(**{"name": "x", "kind": "dmptamp", "stream": 0, **kwargs})
    with pytest.raises(CompareError, match="timing"):
        default_systems(timing="slow")


def test_jobs_and_records_are_picklable() -> None:
    specs = default_systems()
    tasks = make_tasks((3, 4), 2, seed=5)
    jobs = comparison_jobs(specs, tasks, root_seed=5)
    assert len(jobs) == len(specs) * len(tasks)
    assert [(j.plan_length, j.seed_index, j.system.name) for j in jobs[: len(specs)]] == [
        (3, 0, s.name) for s in specs
    ]
    for job in jobs:
        back = pickle.loads(pickle.dumps(job))
        assert back == job and back.entropy == [
            5,
            job.plan_length,
            job.seed_index,
            job.system.stream,
        ]
    record = _records()[0]
    back = pickle.loads(pickle.dumps(record))
    assert back == record and back.to_dict() == record.to_dict()


def test_a_job_solved_in_a_worker_process_gives_the_same_record() -> None:
    """The unit of work is distributable: a spawned worker builds its solver, warms it up and
    solves the job as this process does, with the same result."""
    spec = next(s for s in default_systems() if s.name == "classical")
    (n, i, task), *_ = make_tasks((1,), 1, seed=3)
    job = ComparisonJob(spec, n, i, task, root_seed=3)
    here = solve_one(job)
    assert prepared_solver(spec, 3)[0] is prepared_solver(spec, 3)[0]  # built once per process
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        there = pool.submit(solve_one, job).result(timeout=600)
    assert there.result.status is here.result.status is SolveStatus.SUCCESS
    assert there.result.plan == here.result.plan
    assert there.result.robot_time_s == here.result.robot_time_s
    assert there.result.tcp_path_length_m == here.result.tcp_path_length_m
    for key in ("validity_checks", "ik_calls", "motion_queries"):
        assert there.result.counters[key] == here.result.counters[key]
    assert np.isfinite(there.result.timing.online_s) and there.world_build_s > 0


def test_training_time_is_read_when_present(tmp_path: Path) -> None:
    assert read_training_time(tmp_path) is None
    assert read_training_time(None) is None
    write_json(tmp_path / "train.json", {"seconds": {"pi2": 3.0, "policy": 1.0, "total": 4.5}})
    got = read_training_time(tmp_path)
    assert got is not None and got["seconds"]["total"] == 4.5


class _Tables(HTMLParser):
    """The cell texts of every ``<table>``, by its class: header cells and body rows."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, tuple[list[str], list[list[str]]]] = {}
        self._table: tuple[list[str], list[list[str]]] | None = None
        self._cell: list[str] | None = None
        self._in_head = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "table":
            self._table = self.tables.setdefault(dict(attrs).get("class") or "", ([], []))
        elif tag == "thead":
            self._in_head = True
        elif tag == "tr" and self._table is not None and not self._in_head:
            self._table[1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "thead":
            self._in_head = False
        elif tag in ("td", "th") and self._cell is not None and self._table is not None:
            text = " ".join("".join(self._cell).split())
            (self._table[0] if self._in_head else self._table[1][-1]).append(text)
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def _table(fragment: str, cls: str) -> tuple[list[str], list[list[str]]]:
    parser = _Tables()
    parser.feed(fragment)
    assert cls in parser.tables, f"no table.{cls} in the fragment: {sorted(parser.tables)}"
    return parser.tables[cls]


def test_report_writes_a_png_and_html_with_every_row(tmp_path: Path) -> None:
    from dmptamp.report.compare import comparison_html, plot_comparison

    rows = summarise_rows(_records())
    result = ComparisonResult(
        settings={"plan_lengths": [3, 5], "seeds": 3, "systems": ["dmptamp", "idtmp"]},
        rows=rows,
        tasks=tuple(_records()),
        ratios=ratios(rows),
        training={"source": "x", "seconds": {"total": 4.5, "pi2": 3.0}},
        published={"label": "IDTMP as published", "task_s": {"5": 0.02, "8": 1.4}},
    ).to_dict()
    png = plot_comparison(result, tmp_path / "compare.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fragment = comparison_html(result, "compare.png")
    header, body = _table(fragment, "rows")
    assert header[:4] == ["system", "plan length", "tasks", "success"]
    # one body row per summarised row, in order, each with every column
    assert [(cells[0], int(cells[1]), int(cells[2])) for cells in body] == [
        (r["system"], r["plan_length"], r["n_tasks"]) for r in rows
    ]
    assert all(len(cells) == len(header) for cells in body) and len(body) == 8
    assert "as published" in fragment and "compare.png" in fragment
    assert "4.5 s" in fragment


@pytest.mark.slow
def test_quick_comparison_end_to_end(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The quick run on the real stack: every system solves every task; rows are consistent."""
    from dmptamp.bench.compare import run_comparison

    monkeypatch.setenv("DMPTAMP_CACHE_DIR", str(tmp_path))
    data = run_comparison(quick=True).to_dict()
    systems = {"dmptamp", "dmptamp-optimal", "idtmp", "classical", "classical-fd"}
    assert {r["system"] for r in data["rows"]} == systems
    assert set(data["settings"]["caching"]) == systems
    for row in data["rows"]:
        assert row["success_rate"] == 1.0, row
        parts = sum(row[k]["median"] for k in ("task_s", "motion_s", "integration_s"))
        assert parts > 0
        assert row["robot_time_s"]["median"] > 0 and row["tcp_path_length_m"]["median"] > 0
    for task in data["tasks"]:
        assert task["executed_plan_length"] >= task["plan_length"]
        if task["system"] in ("dmptamp-optimal", "idtmp"):  # shortest plans
            assert task["executed_plan_length"] == task["plan_length"]
    for entry in data["ratios"]:
        assert {"idtmp_over_dmptamp", "classical_over_dmptamp", "classical-fd_over_dmptamp"} <= set(
            entry
        )
    assert "not rerun" in data["published"]["vamp"]["label"]
    assert data["training"] is not None and data["training"]["seconds"]["total"] > 0


def test_robot_time_and_path_are_over_the_tasks_that_reached_their_goal() -> None:
    """A task that timed out has no executed path (robot time 0): it must not pull the row's
    robot-time median down; a row where no task succeeded has none."""

    @dataclass(frozen=True)
    class Moved(SolveResult):
        seconds: float = 0.0

        @property
        def robot_time_s(self) -> float:
            return self.seconds

    def record(seed: int, status: SolveStatus, seconds: float) -> ComparisonRecord:
        result = Moved(
            status=status, plan=(), timing=SolveTiming(1.0, 0.0, 0.0, 0.0), seconds=seconds
        )
        return ComparisonRecord("idtmp", 11, seed, TASK, result)

    some = [
        record(0, SolveStatus.SUCCESS, 20.0),
        record(1, SolveStatus.TIMEOUT, 0.0),
        record(2, SolveStatus.TIMEOUT, 0.0),
    ]
    (row,) = summarise_rows(some)
    assert row["robot_time_s"] == {"median": 20.0, "min": 20.0, "max": 20.0}
    assert row["total_s"]["min"] == pytest.approx(1.0)  # compute still over every task
    (none,) = summarise_rows([record(0, SolveStatus.TIMEOUT, 0.0)])
    assert none["robot_time_s"]["median"] is None
