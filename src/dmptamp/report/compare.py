"""dmptamp against the baselines in the report: the figure, the HTML section, the output directory.

Works on the plain ``compare.json`` dict of :meth:`dmptamp.bench.compare.ComparisonResult.to_dict`
and reads it defensively (an older file without robot times still renders). Every row the
comparison ran (``settings.systems``: ``dmptamp``, ``dmptamp-optimal``, ``idtmp``, ``classical``,
``classical-fd``) has its own colour and marker (:data:`STYLE`); robot time and TCP path length
stand beside online compute in the figure and the table (design.md §11, fairness rule 10).
Figures that are not rerun here (``compare.json``'s ``published``: IDTMP's own curve, VAMP's
figure) appear only labelled "as published, not rerun", each with the source ``compare.json``
cites.
"""

from __future__ import annotations

import html
import io
import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from dmptamp.io import atomic_directory, atomic_write_bytes, write_json

#: Colour and marker of each system of :func:`dmptamp.bench.compare.default_systems`: no two
#: share a colour or a marker.
STYLE: dict[str, tuple[str, str]] = {
    "dmptamp": ("tab:blue", "o"),
    "dmptamp-optimal": ("tab:cyan", "s"),
    "idtmp": ("tab:red", "^"),
    "classical": ("tab:green", "D"),
    "classical-fd": ("tab:purple", "v"),
}
#: Colours and markers for systems :data:`STYLE` does not name, none of them used by STYLE.
EXTRA_COLOURS = ("tab:orange", "tab:brown", "tab:pink", "tab:olive", "black", "gold")
EXTRA_MARKERS = ("P", "X", "<", ">", "*", "h")
#: The published anchors' line colour, line style and marker (never a system's style).
ANCHOR_STYLE = {"idtmp": ("gray", "--", "x"), "vamp": ("dimgray", "-.", "+")}
#: What each row is, for the reader (design.md §11).
SYSTEM_NOTES = {
    "dmptamp": "the shape-policy pipeline (DmpTampSolver) in the run's task-planning mode",
    "dmptamp-optimal": (
        "the same with optimal task planning: the like-for-like row for idtmp, which returns "
        "shortest plans (fairness rule 3)"
    ),
    "idtmp": (
        "the IDTMP-style baseline, re-implemented from Dantam et al. IJRR 2018: incremental Z3 "
        "task planning, OMPL RRT-Connect refinement"
    ),
    "classical": (
        "dmptamp's own task planner, then the same RRT-Connect refinement as idtmp "
        "(fairness rule 9)"
    ),
    "classical-fd": "the same with Fast Downward as the task planner (a process per call)",
}
#: Characters per line of the anchors' legend.
LEGEND_WIDTH = 140
#: Movements per block move (a pick and a place), for VAMP's per-query figure per task.
MOVEMENTS_PER_MOVE = 2


def system_styles(systems: Sequence[str]) -> dict[str, tuple[str, str]]:
    """Colour and marker per system: :data:`STYLE`'s, then distinct extras for other names.

    Systems :data:`STYLE` does not name get, in order, pairs of :data:`EXTRA_COLOURS` and
    :data:`EXTRA_MARKERS` that no other system of ``systems`` has (the first six differ in both
    colour and marker; after 36 they repeat).

    Args:
        systems: The systems' names.

    Returns:
        name -> (matplotlib colour, matplotlib marker).
    """
    pairs = [
        (c, m)
        for k in range(len(EXTRA_MARKERS))
        for c, m in zip(EXTRA_COLOURS, EXTRA_MARKERS[k:] + EXTRA_MARKERS[:k], strict=True)
    ]
    out: dict[str, tuple[str, str]] = {}
    unknown = 0
    for name in dict.fromkeys(systems):
        if name in STYLE:
            out[name] = STYLE[name]
        else:
            out[name] = pairs[unknown % len(pairs)]
            unknown += 1
    return out


def ratio_label(key: str) -> str:
    """``"<a>_over_<b>"`` as ``"a / b"`` (any other key unchanged)."""
    a, sep, b = key.partition("_over_")
    return f"{a} / {b}" if sep and a and b else key


def ratio_text(value: float) -> str:
    """A ratio with the digits it needs: ``31×``, ``2.4×``, ``0.85×``."""
    if value >= 10:
        return f"{value:.0f}×"
    return f"{value:.1f}×" if value >= 1 else f"{value:.2f}×"


def systems_of(result: Mapping[str, Any]) -> list[str]:
    """The comparison's systems in the order they ran (``settings.systems``, else the rows')."""
    named = [str(s) for s in (result.get("settings") or {}).get("systems") or () if s]
    return named or list(dict.fromkeys(str(r.get("system")) for r in result.get("rows") or ()))


def _join(names: Sequence[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def comparison_title(result: Mapping[str, Any]) -> str:
    """Names every row: ``"dmptamp and dmptamp-optimal against idtmp, classical and ..."``.

    The dmptamp rows are those whose name starts with ``dmptamp``, as
    :func:`dmptamp.bench.compare.ratios` divides by them.
    """
    systems = systems_of(result)
    refs = [s for s in systems if s.startswith("dmptamp")]
    others = [s for s in systems if s not in refs]
    if refs and others:
        return f"{_join(refs)} against {_join(others)}"
    return _join(systems) if systems else "the comparison (no rows)"


def _stat(row: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = row.get(key)
    return value if isinstance(value, Mapping) else {}


def _series(
    rows: Sequence[Mapping[str, Any]], system: str, key: str
) -> tuple[list[int], list[float], list[float], list[float]]:
    """(plan lengths, medians, lower and upper error) of one system's ``key`` statistics;
    rows whose median is missing or not positive are left out."""
    pts = []
    for r in rows:
        s = _stat(r, key)
        med = s.get("median")
        if r.get("system") != system or not isinstance(med, (int, float)):
            continue
        if med <= 0:  # a log axis cannot show it; zero robot time: nothing ran
            continue
        lo, hi = s.get("min", med), s.get("max", med)
        pts.append((int(r["plan_length"]), float(med), float(lo), float(hi)))
    pts.sort()
    return (
        [p[0] for p in pts],
        [p[1] for p in pts],
        [p[1] - p[2] for p in pts],
        [p[3] - p[1] for p in pts],
    )


def _anchor_label(published: Mapping[str, Any], what: str, name: str = "IDTMP") -> str:
    """A legend entry: the anchor's source as ``compare.json`` cites it (its ``source``, else
    its ``label``, which then names it), marked "as published, not rerun", and what is drawn."""
    source = published.get("source")
    if source:
        text = f"{name}, as published, not rerun ({source}): {what}"
    else:
        text = f"{published.get('label') or f'{name}, as published, not rerun'}: {what}"
    return textwrap.fill(text, LEGEND_WIDTH)


def comparison_figure(result: Mapping[str, Any]) -> Figure:
    """The comparison's figure: every row against plan length, three panels.

    Left: online compute per task (median, bars min..max over seeds; log scale). Middle: its
    task-planning (solid) and motion (dotted) components (medians; log scale, the left panel's
    axis). Right: robot time per task (median, min..max; linear), from the shared time-optimal
    parameterisation (fairness rule 10); a row whose median robot time is zero (its tasks
    failed before any movement ran) is left out of it. The published anchors (``compare.json``'s
    ``published``) are drawn in grey, never in a system's style, and listed in a legend below
    the panels with their labels and sources: IDTMP's task-planning curve (left and middle) and
    its motion range (a band, middle); VAMP's median planning + simplification time per query,
    times two movements per block move (middle).

    Args:
        result: A ``compare.json`` dict.

    Returns:
        The figure (the caller saves and closes it).
    """
    rows = [r for r in result.get("rows") or () if isinstance(r, Mapping)]
    systems = systems_of(result)
    styles = system_styles(systems)
    fig = plt.figure(figsize=(15.0, 5.0), dpi=100)
    ax_total = fig.add_subplot(1, 3, 1)
    ax_parts = fig.add_subplot(1, 3, 2, sharey=ax_total)
    ax_robot = fig.add_subplot(1, 3, 3)
    for system in systems:
        colour, marker = styles[system]
        xs, med, lo, hi = _series(rows, system, "total_s")
        if xs:
            ax_total.errorbar(xs, med, yerr=[lo, hi], color=colour, marker=marker, capsize=3,
                              label=system)  # fmt: skip
        for key, line in (("task_s", "-"), ("motion_s", ":")):
            xs, med, _, _ = _series(rows, system, key)
            if xs:
                ax_parts.plot(xs, med, line, color=colour, marker=marker, ms=4,
                              label=f"{system} {key[:-2]}")  # fmt: skip
        xs, med, lo, hi = _series(rows, system, "robot_time_s")
        if xs:
            ax_robot.errorbar(xs, med, yerr=[lo, hi], color=colour, marker=marker, capsize=3,
                              label=system)  # fmt: skip
    for r in rows:  # timed-out tasks enter with the time they used: the point is a lower bound
        total = _stat(r, "total_s").get("median")
        if r.get("n_timeouts") and isinstance(total, (int, float)) and total > 0:
            ax_total.annotate(
                f"≥ ({r['n_timeouts']}/{r.get('n_tasks')} timed out)", (r["plan_length"], total),
                textcoords="offset points", xytext=(-95, -3), fontsize=7,
            )  # fmt: skip
    anchors: list[Any] = []
    published = result.get("published") or {}
    task_s = published.get("task_s") or {}
    if task_s:
        colour, line, marker = ANCHOR_STYLE["idtmp"]
        px = sorted(int(k) for k in task_s)
        py = [float(task_s[str(k)]) for k in px]
        for ax in (ax_total, ax_parts):
            ax.plot(px, py, line, color=colour, marker=marker)
        label = _anchor_label(published, "task planning per task")
        anchors.append(Line2D([], [], color=colour, ls=line, marker=marker, label=label))
    motion = published.get("motion_s_range")
    if isinstance(motion, (list, tuple)) and len(motion) == 2:
        lo_s, hi_s = (float(v) for v in motion)
        band = ax_parts.axhspan(lo_s, hi_s, color=ANCHOR_STYLE["idtmp"][0], alpha=0.12, lw=0)
        band.set_label(_anchor_label(published, f"motion planning {lo_s:g}–{hi_s:g} s"))
        anchors.append(band)
    vamp = published.get("vamp") or {}
    per_query = vamp.get("median_planning_with_simplification_s")
    lengths = sorted({int(r["plan_length"]) for r in rows if "plan_length" in r})
    if isinstance(per_query, (int, float)) and lengths:
        colour, line, marker = ANCHOR_STYLE["vamp"]
        ys = [MOVEMENTS_PER_MOVE * n * float(per_query) for n in lengths]
        what = (
            f"{1e6 * per_query:.0f} µs median planning + path simplification per motion query "
            f"(its Panda problems, one core), × {MOVEMENTS_PER_MOVE} movements per block move"
        )
        (vline,) = ax_parts.plot(lengths, ys, line, color=colour, marker=marker,
                                 label=_anchor_label(vamp, what, "VAMP"))  # fmt: skip
        anchors.append(vline)
    ax_total.set_title("online compute per task (median, min..max)", fontsize=10)
    ax_parts.set_title("components: task — , motion ··· (median)", fontsize=10)
    ax_robot.set_title("robot time per task, time-optimal (median, min..max)", fontsize=10)
    for ax in (ax_total, ax_parts):
        ax.set_yscale("log")
    for ax in (ax_total, ax_parts, ax_robot):
        ax.set_xlabel("plan length [block moves]")
        ax.grid(alpha=0.3, which="both")
    ax_total.set_ylabel("online compute [s] (log)")
    ax_robot.set_ylabel("robot time [s]")
    ax_robot.set_ylim(bottom=0)
    if systems and rows:
        ax_total.legend(fontsize=7, title="rows", title_fontsize=7)
        line_key = [
            Line2D([], [], color="black", ls="-", label="task planning"),
            Line2D([], [], color="black", ls=":", label="motion"),
        ]
        ax_parts.legend(handles=line_key, fontsize=7, loc="upper left")
    if anchors:
        fig.legend(handles=anchors, loc="lower center", fontsize=7, frameon=False,
                   title="as published, not rerun (their machines and scenes)",
                   title_fontsize=7)  # fmt: skip
    n_lines = sum(str(a.get_label()).count("\n") + 1 for a in anchors)
    fig.tight_layout(rect=(0.0, (0.06 + 0.03 * n_lines) if anchors else 0.0, 1.0, 1.0))
    return fig


def plot_comparison(result: Mapping[str, Any], path_png: str | os.PathLike[str]) -> Path:
    """:func:`comparison_figure` written as a PNG, atomically.

    Args:
        result: A ``compare.json`` dict.
        path_png: Output path.

    Returns:
        The path written.
    """
    fig = comparison_figure(result)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png")
    finally:
        plt.close(fig)
    return atomic_write_bytes(path_png, buf.getvalue())


def _fmt(stats: Mapping[str, Any] | None, scale: float = 1.0, digits: int = 3) -> str:
    if not stats or not isinstance(stats.get("median"), (int, float)):
        return "–"
    med = scale * float(stats["median"])
    lo, hi = (scale * float(stats.get(k, stats["median"])) for k in ("min", "max"))
    if lo == hi:  # one seed, or all equal: the range says nothing
        return f"{med:.{digits}f}"
    return f"{med:.{digits}f}<br><span class='range'>[{lo:.{digits}f}, {hi:.{digits}f}]</span>"


def _num_cell(stats: Any, digits: int = 3) -> str:
    """A numeric cell: median [min, max], its median as ``data-v``."""
    stats = stats if isinstance(stats, Mapping) else None
    med = stats.get("median") if stats else None
    data_v = f" data-v='{float(med)!r}'" if isinstance(med, (int, float)) else ""
    return f"<td class='num'{data_v}>{_fmt(stats, digits=digits)}</td>"


def _seconds(x: float) -> str:
    if x < 1e-3:
        return f"{1e6 * x:.0f} µs"
    return f"{1e3 * x:.1f} ms" if x < 1 else f"{x:g} s"


def _published_html(published: Mapping[str, Any]) -> str:
    """The anchors that are not rerun, one row each, cited as ``compare.json`` cites them."""
    rows = []
    label = str(published.get("label") or "IDTMP as published, not rerun")
    cite = str(published.get("source") or label)
    task_s = published.get("task_s") or {}
    if task_s:
        pairs = ", ".join(
            f"{k} moves: {float(v):g} s"
            for k, v in sorted(task_s.items(), key=lambda kv: int(kv[0]))
        )
        rows.append(("IDTMP, task planning per task", pairs, "its machine and scenes", cite))
    motion = published.get("motion_s_range")
    if isinstance(motion, (list, tuple)) and len(motion) == 2:
        rows.append(
            ("IDTMP, motion planning per task", f"{motion[0]:g}–{motion[1]:g} s",
             "its machine and scenes", cite)
        )  # fmt: skip
    vamp = published.get("vamp") or {}
    if vamp:
        figures = []
        if isinstance(vamp.get("median_planning_s"), (int, float)):
            figures.append(f"{_seconds(vamp['median_planning_s'])} median planning")
        if isinstance(vamp.get("median_planning_with_simplification_s"), (int, float)):
            figures.append(
                f"{_seconds(vamp['median_planning_with_simplification_s'])} median planning "
                "+ path simplification"
            )
        rows.append(
            ("VAMP, RRT-Connect per motion query", ", ".join(figures) or "–",
             "; ".join(str(vamp[k]) for k in ("problems", "hardware") if vamp.get(k)),
             str(vamp.get("source") or vamp.get("label") or "–"))
        )  # fmt: skip
    if not rows:
        return ""
    body = "".join(
        "<tr class='anchor'>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
        for row in rows
    )
    labels = [label] if task_s or motion else []
    if vamp.get("label"):
        labels.append(str(vamp["label"]))
    return (
        "<h3>As published, not rerun</h3>"
        "<p class='note'>These are the authors' own figures on their own machines and problems, "
        "shown as published and never rerun here (design.md §11); the rows above are measured "
        f"in one run on this machine. {html.escape('; '.join(labels))}.</p>"
        "<table class='published'><thead><tr class='head'><th>anchor</th><th>figure</th>"
        f"<th>measured on</th><th>source</th></tr></thead><tbody>{body}</tbody></table>"
    )


def _ratios_html(entries: Sequence[Mapping[str, Any]]) -> str:
    """One row per ratio (``a / b``), one column per plan length."""
    keys = list(dict.fromkeys(k for e in entries for k in e if k != "plan_length"))
    if not keys:
        return "<p>–</p>"
    head = "".join(f"<th class='num'>{e.get('plan_length')}</th>" for e in entries)
    body = []
    for k in keys:
        cells = "".join(
            f"<td class='num' data-v='{float(e[k])!r}'>{ratio_text(float(e[k]))}</td>"
            if isinstance(e.get(k), (int, float))
            else "<td class='num'>–</td>"
            for e in entries
        )
        body.append(f"<tr class='ratio'><td>{html.escape(ratio_label(k))}</td>{cells}</tr>")
    return (
        "<div class='scroll'><table class='ratios'><thead><tr class='head'>"
        f"<th>ratio, by plan length</th>{head}</tr></thead><tbody>{''.join(body)}</tbody>"
        "</table></div>"
    )


def _systems_html(result: Mapping[str, Any]) -> str:
    """Every row named, in its figure colour, and what each keeps between tasks."""
    settings = result.get("settings") or {}
    caching = settings.get("caching") or {}
    styles = system_styles(systems_of(result))
    items, keeps = [], []
    for name, (colour, _) in styles.items():
        what = SYSTEM_NOTES.get(name, "")
        if name == "dmptamp" and settings.get("task_planning"):
            what += f" ({settings['task_planning']})"
        items.append(
            f"<li><i class='swatch' style='background:{to_hex(colour)}'></i>"
            f"<strong>{html.escape(name)}</strong>{': ' + html.escape(what) if what else ''}</li>"
        )
        if caching.get(name):
            keeps.append(
                f"<li><strong>{html.escape(name)}</strong> {html.escape(str(caching[name]))}</li>"
            )
    shared = settings.get("caching_shared")
    if shared:
        keeps.append(f"<li>Every row alike: {html.escape(str(shared))}.</li>")
    details = (
        "<details class='note'><summary>What each row keeps between tasks (fairness rule 8)"
        f"</summary><ul>{''.join(keeps)}</ul></details>"
        if keeps
        else ""
    )
    return f"<ul class='systems'>{''.join(items)}</ul>{details}"


def comparison_html(result: Mapping[str, Any], png_name: str, link: str | None = None) -> str:
    """An HTML fragment: every row named, the figure, the table of rows, the ratios, the anchors.

    The table has one row per system and plan length: success, online compute and its
    components, robot time [s] and TCP path length [m] per task (median [min, max] over seeds,
    the median also as the cell's ``data-v``) and the counters. The ratios are each baseline's
    median online compute over each dmptamp row's, labelled ``a / b``. The anchors that are not
    rerun close the section, labelled and cited (:func:`comparison_figure` draws them too).

    Args:
        result: A ``compare.json`` dict.
        png_name: The figure's image source: a ``data:`` URI (the report embeds it) or a file
            name relative to the page.
        link: The figure's file relative to the page, linked from the figure (the report's
            embedded figure links to the file written beside it), or None.

    Returns:
        HTML (a ``<section>``; styles are left to the page).
    """
    settings = result.get("settings") or {}
    head = (
        "<tr><th>system</th><th class='num'>plan length</th><th class='num'>tasks</th>"
        "<th class='num'>success</th><th class='num'>total [s]</th><th class='num'>task [s]</th>"
        "<th class='num'>motion [s]</th><th class='num'>integration [s]</th>"
        "<th class='num'>robot time [s]</th><th class='num'>TCP path [m]</th>"
        "<th class='num'>SMT checks</th><th class='num'>motion queries</th></tr>"
    )
    body = []
    for r in result.get("rows") or ():
        smt = r.get("smt_checks")
        mq = r.get("motion_queries")
        timeouts = r.get("n_timeouts")
        body.append(
            f"<tr><td class='system'>{html.escape(str(r.get('system')))}</td>"
            f"<td class='num'>{r.get('plan_length')}</td><td class='num'>{r.get('n_tasks')}</td>"
            f"<td class='num'>{100 * float(r.get('success_rate') or 0):.0f} %"
            f"{f'<br><span class=range>{timeouts} timed out</span>' if timeouts else ''}</td>"
            + "".join(_num_cell(r.get(k)) for k in ("total_s", "task_s", "motion_s"))
            + _num_cell(r.get("integration_s"))
            + _num_cell(r.get("robot_time_s"), digits=2)
            + _num_cell(r.get("tcp_path_length_m"), digits=2)
            + f"<td class='num'>{_fmt(smt, digits=0) if smt else '–'}</td>"
            f"<td class='num'>{_fmt(mq, digits=0) if mq else '–'}</td></tr>"
        )
    training = result.get("training")
    if training and training.get("seconds"):
        secs = training["seconds"]
        total = secs.get("total")
        train_note = (
            (
                f"dmptamp's offline training (once, before any task): {total:.1f} s in total"
                if total is not None
                else "dmptamp's offline training: "
            )
            + " ("
            + ", ".join(f"{k} {v:.3g} s" for k, v in secs.items() if k != "total")
            + ")."
        )
    else:
        train_note = "dmptamp's offline training time: not available (no train.json found)."
    cold = result.get("cold_start") or {}
    cold_note = ""
    if cold:
        cold_note = (
            "Cold start, apart from the rows (the unrecorded first task of each system: "
            "imports, first planner call, compiled kernels, caches primed): "
            + ", ".join(
                f"{k.removesuffix('_s_median').replace('_', ' ')} {v:.2f} s"
                + (" (median)" if k.endswith("_median") else "")
                for k, v in cold.items()
                if isinstance(v, (int, float))
            )
            + "."
        )
    title = comparison_title(result)
    return "\n".join(
        [
            "<section class='compare'>",
            f"<h2>{html.escape(title)} (same scenes, same checker)</h2>",
            _systems_html(result),
            f"<p class='note'>Plan lengths {settings.get('plan_lengths')}, "
            f"{settings.get('seeds')} seed(s) each; dmptamp task planning: "
            f"{html.escape(str(settings.get('task_planning')))}; baseline limit "
            f"{settings.get('time_limit_s')} s per task. Times: online compute (task + motion + "
            "integration), simulated execution excluded; median [min, max] over seeds. "
            "Timed-out tasks count as failures and enter the times with the time they used. "
            "Robot time and TCP path length per task: every movement that ran, from the one "
            "time-optimal parameterisation every row shares (a failed task enters with what "
            "ran, 0 if nothing did; the figure leaves zero medians out).</p>",
            (f"<a href='{html.escape(link)}'>" if link else "")
            + f"<img src='{html.escape(png_name)}' alt='online compute, its components and robot "
            "time against plan length, every row'>" + ("</a>" if link else ""),
            f"<div class='scroll'><table class='rows'><thead>{head}</thead>"
            f"<tbody>{''.join(body)}</tbody></table></div>",
            "<h3>Speed-up: a baseline's median online compute / a dmptamp row's</h3>",
            _ratios_html([e for e in result.get("ratios") or () if isinstance(e, Mapping)]),
            f"<p class='note'>{html.escape(train_note)}</p>",
            f"<p class='note'>{html.escape(cold_note)}</p>" if cold_note else "",
            _published_html(result.get("published") or {}),
            "</section>",
        ]
    )


def write_comparison(
    out_dir: str | os.PathLike[str], result: Mapping[str, Any], *, title: str | None = None
) -> Path:
    """Write a comparison's directory: ``compare.json``, ``compare.png`` and ``report.html``.

    The three files are staged and swapped in together (:func:`dmptamp.io.atomic_directory`):
    if any step fails, ``out_dir`` keeps the files of an earlier run as they were. The page is
    :func:`dmptamp.report.html.write_report` with the comparison alone: this module's section
    and a sortable, filterable table of every task record.

    Args:
        out_dir: The output directory (created).
        result: A ``compare.json`` dict.
        title: The page's title (default: ``"dmptamp compare: "`` and every row named).

    Returns:
        The path of ``report.html``.
    """
    from dmptamp.report.html import write_report

    out = Path(out_dir)
    with atomic_directory(out) as staging:
        write_json(staging / "compare.json", result)
        plot_comparison(result, staging / "compare.png")
        write_report(
            staging,
            [],
            title=title or f"dmptamp compare: {comparison_title(result)}",
            comparison=result,
        )
    return out / "report.html"
