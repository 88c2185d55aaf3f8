"""The HTML report of one or more experiments: summary beside the thesis, tasks, figures, video.

One page per run, ``report.html``, that opens from disk: no server and no external resources. It
embeds its figures (PNG) and its optional video (MP4) as ``data:`` URIs and the run's data
(the ``results.json`` dicts and, for a comparison, the ``compare.json`` dict) as JSON,
read by the page's own plain JavaScript (:mod:`dmptamp.report.page`): sortable and filterable task
tables, each task expandable to its plan, actions, attempts, movements and every shape tried, and
clickable scatters that lead from a point to the task or action behind it. A run with injected
faults (:mod:`dmptamp.report.faults`) also gets a fault summary block and a faults column, and
its tasks expand to their faults and the executive's response. Without JavaScript the summary,
fault and task tables and the figures are plain HTML. The thesis's numbers are those of
design.md §9 (Urbaniak 2021, Figs. 3.8/3.9, Table 3.4, the online-timing plots).

The HTML file alone is the report: it can be mailed or attached on its own. The PNG and MP4
files are also written beside it, and each embedded figure links to its file, which opens on its
own.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dmptamp.io import atomic_write_text
from dmptamp.report.faults import (
    fault_cell,
    fault_cell_html,
    fault_search_text,
    fault_summary_html,
    has_faults,
)
from dmptamp.report.page import data_uri, json_script, page_css, page_script
from dmptamp.report.plots import plot_inputs, plot_timing
from dmptamp.tamp.records import OFFLINE_STAGES

PNG = "image/png"

#: The thesis's results (design.md §9), by experiment; None where the thesis gives no figure.
THESIS: dict[str, dict[str, Any]] = {
    "standard": {
        "tasks": 20,
        "actions": 159,
        "first_attempt_success": 159,
        "succeeded": 159,
        "pick": 159,
        "place_obstacle": 69,
        "place_free": 90,
        "distinct_inputs": 25,
        "distinct_place_obstacle_inputs": 5,
        "rc_range": "0.1 – 0.3",
        "online_compute": "≈ 0.21–0.41 s (motion generation alone)",
        "task_planning": "2–8 ms (search)",
    },
    "generalize": {
        "tasks": 20,
        "actions": 159,
        "first_attempt_success": 159,
        "succeeded": 159,
        "pick": 159,
        "place_obstacle": 62,
        "place_free": 97,
        "distinct_inputs": 76,
        "distinct_place_obstacle_inputs": 48,
        "rc_range": "max ≈ 0.68",
        "online_compute": "≈ 0.21–0.41 s (motion generation alone)",
        "task_planning": "2–8 ms (search)",
    },
}

ROWS: tuple[tuple[str, str], ...] = (
    ("tasks", "tasks"),
    ("tasks_succeeded", "tasks reaching the goal"),
    ("actions", "pick-and-place actions"),
    ("first_attempt_success", "actions successful at the first attempt"),
    ("succeeded", "actions successful"),
    ("pick", "picks"),
    ("place_obstacle", "places over obstacles"),
    ("place_free", "places without obstacles"),
    ("straight_moves", "straight (vertical) movements, no policy"),
    ("distinct_inputs", "distinct (r_c, r_L) inputs"),
    ("distinct_place_obstacle_inputs", "distinct place-over-obstacle inputs"),
    ("rc_range", "r_c range"),
    ("shape_fallbacks", "validation → next shape (before execution)"),
    ("retries", "retries after a failed check"),
    ("replans", "re-plans"),
    ("online_compute", "online compute per task, median (max)"),
    ("online_compute_per_action", "online compute per action, median (max)"),
    ("task_planning", "task planning per task, whole call, median (max)"),
    ("search", "task planning, search alone, median (max)"),
    ("robot_time", "robot time per task (time-optimal), median (max)"),
    ("tcp_path_length", "TCP path length per task, median (max)"),
    ("peak_height", "peak height above the table per movement, median (max)"),
    ("min_clearance", "smallest clearance per movement, median (min)"),
    ("squared_jerk", "integrated squared jerk per movement [rad²/s⁵], median (max)"),
)

#: Path-quality rows: row key -> (``summary`` key, unit shown, scale, format, the bound shown).
QUALITY: dict[str, tuple[str, str, float, str, str]] = {
    "robot_time": ("robot_time_s", "s", 1.0, ".2f", "max"),
    "tcp_path_length": ("tcp_path_length_m", "m", 1.0, ".3f", "max"),
    "peak_height": ("peak_height_m", "m", 1.0, ".3f", "max"),
    "min_clearance": ("min_clearance_m", "mm", 1e3, ".1f", "min"),
    "squared_jerk": ("squared_jerk", "", 1.0, ".3g", "max"),
}


def _ms(stats: Mapping[str, Any] | None) -> str:
    if not isinstance(stats, Mapping) or not isinstance(stats.get("median"), (int, float)):
        return "–"
    top = stats.get("max")
    tail = f" ({1e3 * top:.1f} ms)" if isinstance(top, (int, float)) else ""
    return f"{1e3 * stats['median']:.1f} ms{tail}"


def _cell(summary: Mapping[str, Any], key: str) -> str:
    if key == "rc_range":
        lo, hi = summary.get("rc_min"), summary.get("rc_max")
        if not isinstance(lo, (int, float)) or not isinstance(hi, (int, float)):
            return "–"
        return f"{lo:.3f} – {hi:.3f}"
    if key in ("online_compute", "online_compute_per_action", "task_planning", "search"):
        return _ms(summary.get(f"{key}_s"))
    if key in QUALITY:
        name, unit, scale, fmt, bound = QUALITY[key]
        stats = summary.get(name)
        if not isinstance(stats, Mapping) or not isinstance(stats.get("median"), (int, float)):
            return "–"
        sep = f" {unit}" if unit else ""
        text = f"{scale * stats['median']:{fmt}}{sep}"
        b = stats.get(bound)
        return text + (f" ({scale * b:{fmt}}{sep})" if isinstance(b, (int, float)) else "")
    value = summary.get(key)
    return "–" if value is None else str(value)


def summary_table(results_list: Sequence[Mapping[str, Any]]) -> str:
    """HTML table: one dmptamp column per experiment, each beside the thesis's column."""
    head = ["<thead><tr><th>quantity</th>"]
    for res in results_list:
        name = html.escape(str(res.get("experiment", "")))
        head.append(
            f"<th class='num'>{name}: dmptamp</th><th class='num thesis'>{name}: thesis</th>"
        )
    head.append("</tr></thead>")
    rows = []
    for key, label in ROWS:
        cells = [f"<td>{html.escape(label)}</td>"]
        for res in results_list:
            thesis = THESIS.get(str(res.get("experiment")), {})
            tkey = key.removesuffix("_per_action")
            tval = thesis.get(tkey, "–") if key != "online_compute_per_action" else "–"
            if key in ("tasks_succeeded",):
                tval = thesis.get("tasks", "–")
            cells.append(f"<td>{html.escape(_cell(res.get('summary') or {}, key))}</td>")
            cells.append(f'<td class="thesis">{html.escape(str(tval))}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (
        "<table class='summary'>" + "".join(head) + "<tbody>" + "".join(rows) + "</tbody></table>"
    )


def _num(value: Any) -> float | None:
    """A finite number, or None (records are read defensively: keys may be missing)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def _scaled(scale: float, digits: int) -> Callable[[Any], tuple[float | None, str]]:
    def cell(value: Any) -> tuple[float | None, str]:
        x = _num(value)
        return (None, "–") if x is None else (x, f"{scale * x:.{digits}f}")

    return cell


def _count(value: Any) -> tuple[float | None, str]:
    x = _num(value)
    return (None, "–") if x is None else (x, f"{x:g}")


def _badge(status: Any) -> str:
    text = html.escape(str(status or "–").replace("_", " "))
    cls = "ok" if status == "success" else "warn" if status == "timeout" else "bad"
    return f"<span class='badge {cls}'>{text}</span>"


@dataclass(frozen=True)
class Column:
    """One column of an interactive table.

    Attributes:
        header: Header text, its unit in brackets.
        value: Record -> (sort value or None, shown text); None sorts last.
        numeric: Sorted as numbers and right-aligned.
        render: Record -> the cell's HTML, when it is more than the escaped text shown.
    """

    header: str
    value: Callable[[Mapping[str, Any]], tuple[float | None, str]]
    numeric: bool = True
    render: Callable[[Mapping[str, Any]], str] | None = None


def _actions(task: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    actions = task.get("actions")
    return [a for a in actions if isinstance(a, Mapping)] if isinstance(actions, list) else []


def _first_attempt(task: Mapping[str, Any]) -> tuple[float | None, str]:
    actions = _actions(task)
    n = sum(bool(a.get("first_attempt_success")) for a in actions)
    return float(n), f"{n} / {len(actions)}"


def _sum(key: str) -> Callable[[Mapping[str, Any]], tuple[float | None, str]]:
    def cell(task: Mapping[str, Any]) -> tuple[float | None, str]:
        return _count(sum(_num(a.get(key)) or 0 for a in _actions(task)))

    return cell


def _counter(key: str) -> Callable[[Mapping[str, Any]], tuple[float | None, str]]:
    def cell(task: Mapping[str, Any]) -> tuple[float | None, str]:
        counters = task.get("counters")
        return _count(counters.get(key, 0) if isinstance(counters, Mapping) else None)

    return cell


def _text(key: str) -> Callable[[Mapping[str, Any]], tuple[float | None, str]]:
    return lambda record: (None, str(record.get(key, "") or ""))


def _field(key: str, scale: float = 1.0, digits: int = 1) -> Callable[[Mapping[str, Any]], Any]:
    fmt = _scaled(scale, digits)
    return lambda record: fmt(record.get(key))


#: The task table (results.json's ``tasks``); times are those of the records (design.md §9).
TASK_COLUMNS: tuple[Column, ...] = (
    Column("task", _text("name"), numeric=False),
    Column("status", _text("status"), numeric=False),
    Column("plan length", lambda t: _count(t.get("plan_length"))),
    Column("1st attempt", _first_attempt),
    Column("attempts", _sum("attempts")),
    Column("shape fallbacks", _sum("shape_fallbacks")),
    Column("retries", _counter("retries")),
    Column("re-plans", _counter("replans")),
    Column("online [ms]", _field("online_compute_s", 1e3)),
    Column("task planning [ms]", _field("task_planning_s", 1e3)),
    Column("motion [ms]", _field("motion_s", 1e3)),
    Column("robot time [s]", _field("robot_time_s", 1.0, 2)),
    Column("TCP path [m]", _field("tcp_path_length_m", 1.0, 3)),
    Column("execution [s]", _field("execution_s", 1.0, 2)),
)

#: The task table's column of a run with faults (after ``status``): the number of faults and
#: whether the task reached its goal; sorted by the number.
FAULT_COLUMN = Column("faults, goal", fault_cell, render=fault_cell_html)


def task_columns(results: Mapping[str, Any]) -> tuple[Column, ...]:
    """The task table's columns for a run: :data:`TASK_COLUMNS`, and for a run with faults
    (:func:`~dmptamp.report.faults.has_faults`) :data:`FAULT_COLUMN` after the status."""
    if not has_faults(results):
        return TASK_COLUMNS
    i = next(i for i, c in enumerate(TASK_COLUMNS) if c.header == "status") + 1
    return (*TASK_COLUMNS[:i], FAULT_COLUMN, *TASK_COLUMNS[i:])


#: The comparison's per-task table (compare.json's ``tasks``).
COMPARE_COLUMNS: tuple[Column, ...] = (
    Column("system", _text("system"), numeric=False),
    Column("plan length", lambda r: _count(r.get("plan_length"))),
    Column("seed", lambda r: _count(r.get("seed"))),
    Column("task", _text("task"), numeric=False),
    Column("status", _text("status"), numeric=False),
    Column("executed", lambda r: _count(r.get("executed_plan_length"))),
    Column("online total [s]", _field("total_s", 1.0, 3)),
    Column("task [s]", _field("task_s", 1.0, 3)),
    Column("motion [s]", _field("motion_s", 1.0, 3)),
    Column("integration [s]", _field("integration_s", 1.0, 3)),
    Column("robot time [s]", _field("robot_time_s", 1.0, 2)),
    Column("TCP path [m]", _field("tcp_path_length_m", 1.0, 3)),
    Column("execution [s]", _field("execution_s", 1.0, 2)),
)


def _search_text(record: Mapping[str, Any]) -> str:
    """Lower-case text a filter also matches: the message, notes, the plan's cubes, and the
    kinds, cubes and details of the faults and executive events."""
    parts = [str(record.get("message") or "")]
    notes = record.get("notes")
    if isinstance(notes, list):
        parts.extend(str(n) for n in notes)
    plan = record.get("plan")
    if isinstance(plan, list):
        parts.extend(str(p[0]) for p in plan if isinstance(p, list) and p)
    parts.extend(fault_search_text(record))
    return " ".join(parts).lower()


def interactive_table(
    records: Sequence[Mapping[str, Any]],
    columns: Sequence[Column],
    *,
    kind: str,
    run: int = 0,
    caption: str = "",
) -> str:
    """A plain HTML table that the page's script makes sortable, filterable and expandable.

    Each cell carries its sort value (``data-v``); each row its record's index, status and the
    text a filter matches besides the cells. Without JavaScript it is an ordinary table.

    Args:
        records: The rows' records (``results.json`` tasks or ``compare.json`` tasks).
        columns: The columns.
        kind: ``tasks`` or ``compare``: what the script expands a row into.
        run: Index of the experiment in the page's data (row ids ``run<run>-task<i>``).
        caption: Optional caption.

    Returns:
        The table's HTML.
    """
    # a column no record has a value for (a field older results lack) is left out
    columns = [
        c for c in columns if not c.numeric or any(c.value(r)[0] is not None for r in records)
    ]
    head = "".join(
        f"<th data-type='{'num' if c.numeric else 'text'}'"
        f"{' class=num' if c.numeric else ''}>{html.escape(c.header)}</th>"
        for c in columns
    )
    body = []
    for i, record in enumerate(records):
        cells = []
        for c in columns:
            sort, shown = c.value(record)
            data_v = "" if sort is None else repr(sort)
            if not c.numeric:
                data_v = shown
            if c.render is not None:
                content = c.render(record)
            elif c.header == "status":
                content = _badge(shown)
            else:
                content = html.escape(shown)
            cls = " class='num'" if c.numeric else ""
            cells.append(f"<td{cls} data-v='{html.escape(data_v, quote=True)}'>{content}</td>")
        status = html.escape(str(record.get("status", "")), quote=True)
        search = html.escape(_search_text(record), quote=True)
        row_id = f" id='run{run}-task{i}'" if kind == "tasks" else ""
        body.append(
            f"<tr class='row'{row_id} data-index='{i}' data-status='{status}' "
            f"data-search='{search}'>{''.join(cells)}</tr>"
        )
    cap = f"<caption class='note'>{html.escape(caption)}</caption>" if caption else ""
    # a table wider than the page (long task names, many columns) scrolls in its own box
    return (
        f"<div class='scroll'><table class='interactive' data-kind='{kind}' data-run='{run}'>"
        f"{cap}<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"
    )


def _records(data: Mapping[str, Any], key: str) -> list[Mapping[str, Any]]:
    items = data.get(key)
    return [r for r in items if isinstance(r, Mapping)] if isinstance(items, list) else []


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name) or "run"


def write_report(
    out_dir: str | Path,
    results_list: Sequence[Mapping[str, Any]],
    *,
    title: str = "dmptamp experiments",
    video: str | None = None,
    extra_sections: Sequence[str] = (),
    notes: Sequence[str] = (),
    comparison: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``report.html`` and its figures into ``out_dir``.

    Args:
        out_dir: Directory (created); figures are written beside the HTML.
        results_list: ``results.json`` dicts, one per experiment (may be empty for a page with
            only a comparison).
        title: Page title.
        video: File name (in ``out_dir``) of an MP4 to embed, if any.
        extra_sections: HTML fragments appended (e.g. a comparison section made elsewhere).
        notes: Plain-text notes listed under the summary.
        comparison: A ``compare.json`` dict: its section (figure ``compare.png``, written here
            if absent, the table of every row, the ratios) and a sortable table of its task
            records are added, and it is embedded with the page's data.

    Returns:
        The path of ``report.html``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = list(results_list)
    names = [str(res.get("experiment", f"run {i}")) for i, res in enumerate(runs)]
    fault_runs = [has_faults(res) for res in runs]
    toc = ["<a href='#summary'>summary</a>"] if runs else []
    toc += ["<a href='#faults'>faults</a>"] if any(fault_runs) else []
    toc += [f"<a href='#tasks-{_slug(n)}'>tasks: {html.escape(n)}</a>" for n in names]
    toc += ["<a href='#figures'>figures</a>"] if runs else []
    toc += ["<a href='#video'>video</a>"] if video else []
    toc += ["<a href='#comparison'>comparison</a>"] if comparison is not None else []
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{html.escape(title)}</title><style>{page_css()}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<nav class='toc'>{''.join(toc)}</nav>",
        "<noscript><p class='note'>Sorting, filtering, the per-task details and the clickable "
        "figures need JavaScript; the tables below and results.json hold the same data."
        "</p></noscript>",
    ]
    if runs:
        parts += [
            "<h2 id='summary'>Summary beside the thesis</h2>",
            f"<div class='scroll'>{summary_table(runs)}</div>",
            "<p class='note'>Thesis: Urbaniak 2021 (design.md §9). Online compute here = task "
            "planning, observation, obstacle encoding, policy, DMP rollout, IK, collision "
            "validation and checks, summed over the task; simulated execution is excluded. The "
            "thesis's online figure is motion generation alone in MATLAB (no IK or collision "
            "validation).</p>",
        ]
    if notes:
        parts.append("<ul class='note'>")
        parts.extend(f"<li>{html.escape(n)}</li>" for n in notes)
        parts.append("</ul>")
    if any(fault_runs):
        parts += [
            "<h2 id='faults'>Faults and recovery</h2>",
            "<p class='note'>Faults injected into the simulated world while the tasks ran "
            "(push, slip, block, noise, knock) and what the executive made of them, counted as "
            "the records account them. A task's row (▸) lists its faults in time order: what "
            "each did, whether and by which executive event it was detected, the executive's "
            "events that followed it (re-plans, rescues, re-routes, clears) and whether the "
            "task recovered.</p>",
        ]
        parts += [
            fault_summary_html(res, i, f"faults-{_slug(name)}")
            for i, (res, name) in enumerate(zip(runs, names, strict=True))
            if fault_runs[i]
        ]
    for i, (res, name) in enumerate(zip(runs, names, strict=True)):
        tasks = _records(res, "tasks")
        fault_note = (
            " The faults column: the faults injected into the task and whether it reached its "
            "goal (the real final state); ▸ lists them with the executive's response."
            if fault_runs[i]
            else ""
        )
        parts += [
            f"<h2 id='tasks-{_slug(name)}'>{html.escape(name)}: tasks</h2>",
            "<p class='note'>Click a header to sort (again to reverse); type to filter; "
            "▸ opens a task: its plan, and per action its stage timings and every attempt "
            "with its movements and the shapes tried. Online compute includes task planning; "
            f"execution is the simulator's wall time.{fault_note}</p>",
            interactive_table(tasks, task_columns(res), kind="tasks", run=i),
        ]
    if runs:
        parts.append("<h2 id='figures'>Figures</h2>")
    for i, name in enumerate(names):
        parts += [
            f"<div class='explore-block' data-run='{i}' hidden>",
            f"<h3>{html.escape(name)}: drill down from a figure</h3>",
            "<p class='note'>The policy inputs (r_c, r_L), one point per distinct pair, and each "
            "task's online compute against its plan length: click a point to list the "
            "movements or the task behind it; a link opens it in the task table.</p>",
            f"<div class='explore' data-run='{i}'></div></div>",
        ]
    figures = []
    for res, name in zip(runs, names, strict=True):
        png = f"inputs_{name}.png"
        plot_inputs(res, out / png)
        figures.append(
            f"<figure><a href='{html.escape(png)}'><img src='{data_uri(out / png, PNG)}' "
            f"alt='(r_c, r_L) inputs of {html.escape(name)}'></a><figcaption>"
            f"{html.escape(name)}: policy inputs (cf. thesis Figs. 3.8/3.9)</figcaption></figure>"
        )
    if runs:
        plot_timing(runs, out / "timing.png")
        figures.append(
            f"<figure><a href='timing.png'><img src='{data_uri(out / 'timing.png', PNG)}' "
            "alt='timing against plan "
            "length'></a><figcaption>Online compute and task planning against plan length"
            "</figcaption></figure>"
        )
        parts += [
            "<h3>The figures as images (the thesis's style)</h3>",
            f"<div class='figures'>{''.join(figures)}</div>",
        ]
    if video:
        parts += [
            "<h2 id='video'>Video of one task</h2>",
            f"<video controls preload='metadata' width='640' "
            f"src='{data_uri(out / video, 'video/mp4')}'></video>",
            f"<p class='note'><a href='{html.escape(video)}'>{html.escape(video)}</a></p>",
        ]
    parts.extend(extra_sections)
    if comparison is not None:
        from dmptamp.report.compare import comparison_html, plot_comparison

        if not (out / "compare.png").exists():
            plot_comparison(comparison, out / "compare.png")
        parts += [
            "<div id='comparison'></div>",
            comparison_html(comparison, data_uri(out / "compare.png", PNG), link="compare.png"),
            "<h3>Every comparison task</h3>",
            interactive_table(_records(comparison, "tasks"), COMPARE_COLUMNS, kind="compare"),
        ]
    data = {
        "runs": runs,
        "fault_runs": fault_runs,
        "comparison": comparison,
        "offline_stages": list(OFFLINE_STAGES),
    }
    parts += [json_script(data), f"<script>{page_script()}</script>", "</body></html>"]
    path = atomic_write_text(out / "report.html", "\n".join(parts))
    os.chmod(path, 0o644)  # a page to open and share, not a private temp file
    return path
