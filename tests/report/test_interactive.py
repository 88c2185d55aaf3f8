"""The interactive report, opened in headless Chromium: no console or page error, the task table
sorts, filters and expands to the actions, shapes and colliding bodies; the page loads nothing
from outside and fits 1280 px.

Data: a tiny real experiment (2 standard tasks through the real pipeline), a constructed run whose
records hold a failed action, shapes that collided and fields the page does not know yet, and a
comparison built from the real records. The browser is Debian's ``chromium`` driven by the
``playwright`` package; without either, the browser test is skipped.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmptamp.bench.compare import (
    PUBLISHED_IDTMP_MOTION_S,
    PUBLISHED_IDTMP_TASK_S,
    PUBLISHED_VAMP,
    ComparisonRecord,
    ComparisonResult,
    ratios,
    summarise_rows,
)
from dmptamp.bench.experiments import TaskRecord, TaskSpec, Variation, summarise
from dmptamp.report.compare import STYLE, comparison_title, ratio_label
from dmptamp.report.html import write_report
from dmptamp.report.page import DATA_ID, json_script
from dmptamp.symbolic.task import PickPlace, Task
from dmptamp.tamp.records import (
    ActionRecord,
    AttemptRecord,
    MovementRecord,
    MovementStatus,
    ShapeTried,
    SolveResult,
    SolveStatus,
    SolveTiming,
    StageTimes,
)

HOSTILE = "stuck </script><script>window.__pwned = 1</script> & <!-- here"


def _move(
    kind: str,
    status: MovementStatus = MovementStatus.SUCCESS,
    shapes: tuple[ShapeTried, ...] = (),
    message: str = "",
) -> MovementRecord:
    inputs = shapes[-1].inputs if shapes else (0.2, 1.0)
    shapes = shapes or (ShapeTried(inputs, "success", source="policy"),)
    return MovementRecord(kind, status, inputs, 0.15, shapes, ("cube5",), False, message)


def _task(name: str, result: SolveResult, seed: int) -> TaskRecord:
    task = Task(3, 3, {"cube1": (0, 0), "cube5": (1, 1)}, {"cube1": (2, 2)}, name=name)
    return TaskRecord(TaskSpec(task, Variation(), (0, seed)), result, 2.0)


def constructed_run() -> dict[str, Any]:
    """Four tasks: a retried collision, a failure, two plain successes; plus future fields."""
    act = PickPlace("cube1", (0, 0), (2, 2))
    stages = StageTimes(observe=1e-4, ik=2e-3, validate=3e-3, execute=0.4, check=2e-4)
    collided = (
        ShapeTried(
            (0.1, 0.6), "collision", 41, ("cube1", "cube5"), "held cube hits cube5", "policy"
        ),
        ShapeTried((0.2, 0.6), "success", source="r_c + 0.1"),
    )
    retried = ActionRecord(
        0,
        act,
        True,
        (
            AttemptRecord(
                1,
                _move("pick"),
                _move("place_obstacle", MovementStatus.COLLISION, collided, "contact in execution"),
                None,
                "execution stopped at a contact",
            ),
            AttemptRecord(2, None, _move("place_obstacle"), True),
        ),
        stages + stages,
    )
    no_shape = (
        ShapeTried((0.3, 0.5), "collision", 12, ("wrist_3_link", "cube2"), source="policy"),
        ShapeTried((0.4, 0.5), "ik_failed", 7, None, "no IK solution", "r_c + 0.1"),
    )
    failed = ActionRecord(
        1,
        act,
        False,
        tuple(
            AttemptRecord(
                i,
                _move("pick"),
                _move("place_obstacle", MovementStatus.NO_VALID_SHAPE, no_shape, "no valid shape"),
            )
            for i in (1, 2, 3)
        ),
        stages + stages + stages,
    )
    plain = ActionRecord(
        0, act, True, (AttemptRecord(1, _move("pick"), _move("place_free"), True),), stages
    )
    tasks = [
        _task("task-collided", SolveResult(SolveStatus.SUCCESS, (act,),
              SolveTiming(0.004, 0.012, 0.001, 0.8), (retried,), {"retries": 1}), 0),
        _task("task-failed", SolveResult(SolveStatus.MOTION_FAILED, (act, act),
              SolveTiming(0.003, 0.020, 0.001, 1.2), (plain, failed), {"retries": 2},
              HOSTILE, ("re-planned once",)), 1),
        _task("task-quick", SolveResult(SolveStatus.SUCCESS, (act,),
              SolveTiming(0.001, 0.002, 0.0005, 0.4), (plain,)), 2),
        _task("task-slow", SolveResult(SolveStatus.SUCCESS, (act,) * 3,
              SolveTiming(0.030, 0.050, 0.002, 1.5), (plain,) * 3), 3),
    ]  # fmt: skip
    data = {
        "format_version": 2,
        "experiment": "constructed",
        "summary": summarise(tasks),
        "tasks": [t.to_dict() for t in tasks],
    }
    # fields a later records format may add: rendered generically, never an error
    place = data["tasks"][0]["actions"][0]["attempt_log"][1]["place"]
    place["quality"] = {
        "robot_time_s": 1.84,
        "tcp_path_length_m": 0.412,
        "peak_height_m": 0.191,
        "min_clearance_m": 0.012,
        "squared_jerk": 35.2,
    }
    place["future_flag"] = True
    data["tasks"][0]["actions"][0]["attempt_log"][0]["place"]["shapes_tried"][0]["margin_m"] = 0.0
    data["tasks"][0]["new_stage_s"] = 0.25
    data["tasks"][2]["online_compute_s"] = float("nan")  # not a number: shown as –, sorted last
    return data


def comparison(records: tuple[TaskRecord, ...]) -> dict[str, Any]:
    """A compare.json dict from the real records (as ``dmptamp``; slower copies of them as
    ``classical`` and ``classical-fd``), a constructed timeout (``idtmp``) and the anchors."""
    rows = []
    for r in records:
        n = len(r.result.plan)
        rows.append(ComparisonRecord("dmptamp", n, 0, r.spec.task, r.result))
        timing = SolveTiming(120.0, 3.0, 0.1, 0.0)
        counters = {"smt_checks": 40, "motion_queries": 9}
        timeout = SolveResult(SolveStatus.TIMEOUT, (), timing, counters=counters, message="limit")
        rows.append(ComparisonRecord("idtmp", n, 0, r.spec.task, timeout))
        for k, name in enumerate(("classical", "classical-fd"), start=2):
            t = r.result.timing
            slower = replace(t, task_s=k * t.task_s, motion_s=10 * k * t.motion_s)
            rows.append(ComparisonRecord(name, n, 0, r.spec.task, replace(r.result, timing=slower)))
    summary = summarise_rows(rows)
    systems = ["dmptamp", "idtmp", "classical", "classical-fd"]
    return ComparisonResult(
        {"plan_lengths": sorted({r.plan_length for r in rows}), "seeds": 1, "time_limit_s": 120,
         "systems": systems},
        summary,
        tuple(rows),
        ratios(summary),
        published={
            "label": "IDTMP as published (Dantam et al. IJRR 2018; design.md §9; not rerun)",
            "task_s": {str(k): v for k, v in PUBLISHED_IDTMP_TASK_S.items()},
            "motion_s_range": list(PUBLISHED_IDTMP_MOTION_S),
            "vamp": dict(PUBLISHED_VAMP),
        },
    ).to_dict()  # fmt: skip


@pytest.fixture(scope="module")
def report(
    real_run: tuple[dict[str, Any], tuple[TaskRecord, ...]],
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[Path, list[dict[str, Any]], dict[str, Any]]:
    out = tmp_path_factory.mktemp("report")
    runs = [real_run[0], constructed_run()]
    compare = comparison(real_run[1])
    path = write_report(out, runs, title="report under test", comparison=compare)
    return path, runs, compare


def _embedded(text: str) -> Any:
    match = re.search(rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>', text, re.S)
    assert match is not None
    return json.loads(match.group(1))


def test_json_script_keeps_script_and_comment_tags_inside() -> None:
    data = {"message": HOSTILE, "x": [1.5, float("inf")], "a": np.float64(0.25), "u": "\u2028"}
    element = json_script(data)
    assert element.count("</script") == 1 and "<!--" not in element and "<script>" not in element
    assert _embedded(element) == {"message": HOSTILE, "x": [1.5, None], "a": 0.25, "u": "\u2028"}


def test_report_embeds_the_records_and_reads_without_javascript(
    report: tuple[Path, list[dict[str, Any]], dict[str, Any]],
) -> None:
    path, runs, compare = report
    text = path.read_text(encoding="utf-8")
    data = _embedded(text)
    assert data["runs"][0] == runs[0]  # the results.json dict, exactly
    assert data["runs"][1]["tasks"][2]["online_compute_s"] is None  # NaN is not JSON
    assert data["comparison"]["rows"] == json.loads(json.dumps(compare["rows"]))
    # nothing from outside: no links, no external scripts or styles
    assert "http" not in text and "<link" not in text and "<script src" not in text
    # the static tables are plain HTML: the summary, one task row per task, every compare task
    assert text.count("class='summary'") == 1
    assert text.count("<tr class='row'") == 2 + 4 + len(compare["tasks"])
    assert ">task-failed<" in text and "motion failed" in text
    assert (path.parent / "compare.png").stat().st_size > 1000


def test_a_comparison_alone_makes_a_page(
    report: tuple[Path, list[dict[str, Any]], dict[str, Any]], tmp_path: Path
) -> None:
    """``dmptamp compare``'s output directory can get a page of its own: no runs, one comparison."""
    compare = report[2]
    text = write_report(tmp_path, [], title="comparison", comparison=compare).read_text("utf-8")
    assert "class='summary'" not in text and "data-kind='compare'" in text
    assert text.count("<tr class='row'") == len(compare["tasks"])
    assert (tmp_path / "compare.png").exists()


def test_the_html_file_alone_holds_its_figures_and_video(tmp_path: Path) -> None:
    """Figures and video are embedded as data URIs, byte for byte the files written beside the
    page (which each figure links to)."""
    bare = {"experiment": "bare", "tasks": [{"name": "t0", "plan_length": 2}]}
    video = b"\x00\x00\x00\x18ftypmp42 not a real film, only bytes to embed"
    (tmp_path / "video.mp4").write_bytes(video)
    text = write_report(tmp_path, [bare], video="video.mp4").read_text(encoding="utf-8")
    sources = re.findall(r"<(?:img|video)[^>]* src='([^']*)'", text)
    assert len(sources) == 3 and all(src.startswith("data:") for src in sources)
    files = {"image/png": ["inputs_bare.png", "timing.png"], "video/mp4": ["video.mp4"]}
    for mime, names in files.items():
        embedded = [s for s in sources if s.startswith(f"data:{mime};base64,")]
        decoded = [base64.b64decode(s.split(",", 1)[1]) for s in embedded]
        assert decoded == [(tmp_path / n).read_bytes() for n in names]


def test_report_keeps_working_without_optional_fields(tmp_path: Path) -> None:
    """A results dict with only a name and bare tasks still gives a page (read defensively)."""
    bare = {"experiment": "bare", "tasks": [{"name": "t0"}, {"name": "t1", "actions": [{}]}]}
    text = write_report(tmp_path, [bare]).read_text(encoding="utf-8")
    assert ">t0<" in text and ">t1<" in text and _embedded(text)["runs"] == [bare]


def _index(page: Any, table: str, header: str) -> int:
    return [t.strip() for t in page.locator(f"{table} thead th").all_inner_texts()].index(header)


def _sort(page: Any, table: str, header: str) -> None:
    """Click the header whose text is exactly ``header``."""
    page.locator(f"{table} thead th").nth(_index(page, table, header)).click()


def _column(page: Any, table: str, header: str) -> list[str]:
    """The sort values of a column, in the order the visible rows show them."""
    i = _index(page, table, header)
    return page.eval_on_selector_all(
        f"{table} > tbody > tr.row:not([hidden])", f"rows => rows.map(r => r.cells[{i}].dataset.v)"
    )


def test_report_in_chromium(
    browser: Any,
    report: tuple[Path, list[dict[str, Any]], dict[str, Any]],
    tmp_path: Path,
) -> None:
    path, runs, compare = report
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    requests: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(path.as_uri())
    page.wait_for_selector("html[data-ready='1']", timeout=5000)

    real, made = "table[data-kind='tasks'][data-run='0']", "table[data-kind='tasks'][data-run='1']"
    assert page.locator(f"{real} > tbody > tr.row").count() == len(runs[0]["tasks"]) == 2
    assert page.locator(f"{made} > tbody > tr.row").count() == 4

    # sorting: plan length of the real tasks, then online compute of the constructed ones
    lengths = [t["plan_length"] for t in runs[0]["tasks"]]
    _sort(page, real, "plan length")
    assert [float(v) for v in _column(page, real, "plan length")] == sorted(lengths)
    _sort(page, real, "plan length")
    assert [float(v) for v in _column(page, real, "plan length")] == sorted(lengths, reverse=True)
    online = [t["online_compute_s"] for t in runs[1]["tasks"]]
    finite = sorted(x for x in online if x == x)
    _sort(page, made, "online [ms]")
    assert _column(page, made, "online [ms]") == [repr(x) for x in finite] + [""]  # blanks last
    _sort(page, made, "online [ms]")
    assert _column(page, made, "online [ms]") == [repr(x) for x in finite[::-1]] + [""]
    _sort(page, made, "task")
    assert _column(page, made, "task") == sorted(t["name"] for t in runs[1]["tasks"])

    # filtering: free text, then the status menu
    controls = page.locator(".controls").nth(1)
    controls.locator("input").fill("task-fail")
    assert _column(page, made, "task") == ["task-failed"]
    assert "1 of 4" in controls.locator(".count").inner_text()
    controls.locator("input").fill("")
    controls.locator("select").select_option("motion_failed")
    assert _column(page, made, "task") == ["task-failed"]
    controls.locator("select").select_option("")
    assert len(_column(page, made, "task")) == 4

    # expanding: a real task shows its actions; the constructed one its collision
    page.click(f"{real} #run0-task0 button.toggle")
    detail = page.locator(f"{real} tr.detail-row").first
    assert detail.is_visible()
    assert detail.locator("table.actions > tbody > tr.action").count() == lengths[0]
    assert detail.locator("ol.plan > li").count() == lengths[0]
    page.click(f"{made} #run1-task0 button.toggle")
    page.click("#run1-task0-action0 button.toggle")
    action = page.locator("#run1-task0-action0 + tr.detail-row")
    assert action.locator("details.attempt").count() == 2
    assert "cube1 ↔ cube5" in action.locator("td.bodies").all_inner_texts()
    assert "collision" in action.inner_text() and "held cube hits cube5" in action.inner_text()
    text = action.inner_text()
    assert "path metrics" in text and "1.84 s" in text and "0.412 m" in text  # quality, generic
    assert "future flag" in text and "margin" in text
    page.click(f"{made} #run1-task1 button.toggle")
    assert HOSTILE in page.locator("#run1-task1 + tr.detail-row").inner_text()
    assert page.evaluate("window.__pwned === undefined")

    # drilling from a figure: a point of the inputs scatter lists movements that open their task
    page.locator(".explore[data-run='0'] svg .pt").first.click()
    page.locator(".explore[data-run='0'] .picked a").first.click()
    assert page.locator(f"{real} tr.row button[aria-expanded='true']").count() >= 1

    # the comparison: every task record, sortable
    cmp_table = "table[data-kind='compare']"
    assert page.locator(f"{cmp_table} > tbody > tr.row").count() == len(compare["tasks"])
    _sort(page, cmp_table, "online total [s]")
    totals = [float(v) for v in _column(page, cmp_table, "online total [s]")]
    assert totals == sorted(totals) and len(totals) == len(compare["tasks"])
    _sort(page, cmp_table, "robot time [s]")
    robot = [float(v) for v in _column(page, cmp_table, "robot time [s]")]
    assert robot == sorted(t["robot_time_s"] for t in compare["tasks"]) and max(robot) > 0
    _sort(page, cmp_table, "TCP path [m]")
    tcp = [float(v) for v in _column(page, cmp_table, "TCP path [m]")]
    assert tcp == sorted(t["tcp_path_length_m"] for t in compare["tasks"])
    _check_comparison_section(page, compare)

    page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
    # the HTML file alone, away from its PNGs, still shows every figure
    alone = tmp_path / "alone" / "report.html"
    alone.parent.mkdir()
    shutil.copy(path, alone)
    page.goto(alone.as_uri())
    page.wait_for_selector("html[data-ready='1']", timeout=5000)
    page.wait_for_load_state("load")
    sizes = page.eval_on_selector_all("img", "els => els.map(e => e.complete && e.naturalWidth)")
    assert len(sizes) >= 3 and all(w and w > 100 for w in sizes), sizes
    assert (tmp_path / "report.png").stat().st_size > 10_000
    width = page.evaluate("document.documentElement.scrollWidth")
    assert width <= 1280, f"horizontal overflow: {width} px"
    assert errors == []
    assert all(u.startswith("file://") for u in requests), requests
    page.close()

    # an address names a task's action: the page opens there, expanded
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri() + "#run1-task0-action0")
    page.wait_for_selector("html[data-ready='1']", timeout=5000)
    assert page.locator("#run1-task0-action0 + tr.detail-row td.bodies").first.is_visible()
    assert errors == []
    page.close()


def _check_comparison_section(page: Any, compare: dict[str, Any]) -> None:
    """The section names every row in its figure colour; the table of rows holds compare.json's
    robot times and TCP paths; the ratios are labelled ``a / b``; the anchors are cited."""
    section = page.locator("section.compare")
    assert comparison_title(compare) in section.locator("h2").inner_text()
    swatches = section.locator("ul.systems i.swatch")
    colours = swatches.evaluate_all("els => els.map(e => getComputedStyle(e).backgroundColor)")
    assert len(colours) == len(set(colours)) == len(compare["settings"]["systems"]) == 4
    table = "section.compare table.rows"
    header = [t.strip() for t in page.locator(f"{table} thead th").all_inner_texts()]
    for column, key in (("robot time [s]", "robot_time_s"), ("TCP path [m]", "tcp_path_length_m")):
        i = header.index(column)
        cells = page.eval_on_selector_all(
            f"{table} tbody tr", f"rows => rows.map(r => [r.cells[{i}].dataset.v, "
            f"r.cells[{i}].innerText.split('\\n')[0]])"
        )  # fmt: skip
        # a row where no task reached its goal (the constructed idtmp timeout) has no median
        medians = [r[key]["median"] for r in compare["rows"]]
        assert None in medians and any(m is not None for m in medians)
        assert [None if v is None else float(v) for v, _ in cells] == medians
        assert [text for _, text in cells] == ["–" if m is None else f"{m:.2f}" for m in medians]
    labels = page.locator("section.compare table.ratios tbody td:first-child").all_inner_texts()
    keys = list(dict.fromkeys(k for e in compare["ratios"] for k in e if k != "plan_length"))
    assert labels == [ratio_label(k) for k in keys] and len(keys) == 3
    assert "idtmp / dmptamp" in labels and "classical-fd / dmptamp" in labels
    anchors = page.locator("section.compare table.published tbody tr").all_inner_texts()
    assert len(anchors) == 3 and PUBLISHED_VAMP["source"] in anchors[2]
    assert set(STYLE) >= set(compare["settings"]["systems"])


def test_report_without_javascript_shows_the_tables(
    browser: Any, report: tuple[Path, list[dict[str, Any]], dict[str, Any]]
) -> None:
    context = browser.new_context(
        java_script_enabled=False, viewport={"width": 1280, "height": 900}
    )
    page = context.new_page()
    page.goto(report[0].as_uri())
    assert page.locator("table.summary").is_visible()
    assert page.locator("table[data-kind='tasks'] > tbody > tr.row").count() == 6
    assert page.locator("button.toggle").count() == 0
    context.close()
