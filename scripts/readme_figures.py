"""Rewrite the figures block of README.md from the files ``make demo`` wrote.

Usage: ``python scripts/readme_figures.py [--demo out/demo] [--train DIR] [--check]``.
Reads ``results_standard.json``, ``results_generalize.json``, ``results_mixed.json`` and
``compare.json`` of the demo, ``compare.json`` of a full comparison if one was written to
``out/compare`` (``--compare``), the ablations ``out/ablate-<experiment>/ablation.json`` that
``make ablation`` writes (``--ablation``), ``out/bench/cold_start.json`` of
``benchmarks/bench_cold_start.py`` and ``out/bench/faults*.json`` of ``benchmarks/bench_faults.py``
(``--bench``; ``faults.json`` from its default seeds, e.g. ``faults-5-9.json`` from
``--seeds 5-9 --out out/bench/faults-5-9.json``), and
``train.json`` of the policy it used (default: the cached default policy), and replaces the text
between ``<!-- figures:begin -->`` and ``<!-- figures:end -->`` in README.md. No number in that
block is typed by hand.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
from pathlib import Path
from typing import Any

from dmptamp.io import atomic_write_text, read_json
from dmptamp.policy.default import cache_dir

BEGIN, END = "<!-- figures:begin -->", "<!-- figures:end -->"
THESIS = {  # design.md §9 (T): the thesis's own results
    "actions": "159",
    "first": "159/159",
    "obstacle_free": {"standard": "69 / 90", "generalize": "62 / 97"},
    "distinct": {"standard": "25 (5)", "generalize": "76 (48)"},
    "rc": {"standard": "0.1 – 0.3", "generalize": "max ≈ 0.68"},
}


def _ms(stat: dict[str, float]) -> str:
    return f"{1000 * stat['median']:.1f} ms (max {1000 * stat['max']:.1f})"


def _place_rc_range(summary: dict[str, Any]) -> str:
    rcs = [
        a["place"]["inputs"][0]
        for t in summary["_tasks"]
        for a in t["actions"]
        if a.get("place") and a["place"].get("inputs")
    ]
    return f"{min(rcs):.2f} – {max(rcs):.2f}"


def _eight_action_online(summary: dict[str, Any]) -> str:
    times = sorted(t["online_compute_s"] for t in summary["_tasks"] if t["plan_length"] == 8)
    if not times:
        return "–"
    return f"{1000 * statistics.median(times):.1f} ms ({len(times)} tasks)"


def experiments_table(demo: Path) -> list[str]:
    mixed = (demo / "results_mixed.json").exists()  # demos before the mixed experiment lack it
    rows = [
        "| | standard | thesis | generalize | thesis |" + (" mixed |" if mixed else ""),
        "| --- | --- | --- | --- | --- |" + (" --- |" if mixed else ""),
    ]
    names = ("standard", "generalize", "mixed") if mixed else ("standard", "generalize")
    data = {e: read_json(demo / f"results_{e}.json") for e in names}
    s = {e: d["summary"] | {"_tasks": d["tasks"]} for e, d in data.items()}

    def row(label: str, value: Any, thesis: Any) -> str:
        t = thesis if isinstance(thesis, dict) else {"standard": thesis, "generalize": thesis}
        line = (
            f"| {label} | {value(s['standard'])} | {t['standard']} | "
            f"{value(s['generalize'])} | {t['generalize']} |"
        )
        return line + (f" {value(s['mixed'])} |" if mixed else "")

    rows += [
        row("tasks reaching the goal", lambda x: f"{x['tasks_succeeded']}/{x['tasks']}", "20/20"),
        row("actions", lambda x: x["actions"], THESIS["actions"]),
        row(
            "actions successful at the first attempt",
            lambda x: f"{x['first_attempt_success']}/{x['actions']}",
            THESIS["first"],
        ),
        row(
            "places over obstacles / free",
            lambda x: f"{x['place_obstacle']} / {x['place_free']}",
            THESIS["obstacle_free"],
        ),
        row(
            "distinct (r_c, r_L) inputs (place over obstacles)",
            lambda x: f"{x['distinct_inputs']} ({x['distinct_place_obstacle_inputs']})",
            THESIS["distinct"],
        ),
        row("plan lengths", lambda x: f"{min(x['plan_lengths'])}–{max(x['plan_lengths'])}", "5–10"),
        row("r_c range (all movements)", lambda x: f"{x['rc_min']:.2f} – {x['rc_max']:.2f}", "–"),
        row("r_c range of places", _place_rc_range, THESIS["rc"]),
        row("online compute per task, median", lambda x: _ms(x["online_compute_s"]), "–"),
        row(
            "online compute per action, median",
            lambda x: _ms(x["online_compute_per_action_s"]),
            "–",
        ),
        row("online compute per 8-action task, median", _eight_action_online, "≈ 0.33 s *"),
        row("task planning per task (whole call)", lambda x: _ms(x["task_planning_s"]), "–"),
        row("task planning, search alone", lambda x: _ms(x["search_s"]), "2–8 ms"),
        row("robot time per task, median", lambda x: _seconds(x.get("robot_time_s")), "–"),
        row("TCP path per task, median", lambda x: _metres(x.get("tcp_path_length_m")), "–"),
    ]
    return rows


def _seconds(stat: dict[str, Any] | None) -> str:
    if not stat or stat.get("median") is None:
        return "–"
    return f"{stat['median']:.1f} s ({stat['min']:.1f}–{stat['max']:.1f})"


def _metres(stat: dict[str, Any] | None, scale: float = 1.0, unit: str = "m") -> str:
    if not stat or stat.get("median") is None:
        return "–"
    m, lo, hi = (scale * stat[k] for k in ("median", "min", "max"))
    return f"{m:.2f} {unit} ({lo:.2f}–{hi:.2f})"


def faults_table(results: dict[str, Any]) -> list[str]:
    """Per fault kind of a run with faults: injected, changing the state, detected, recovered."""
    f = results["summary"]["faults"]
    rows = [
        "| fault | injected | changed the state | detected | task reached its goal |",
        "| --- | --- | --- | --- | --- |",
    ]
    for kind, k in f["by_kind"].items():
        rows.append(
            f"| {kind} | {k['injected']} | {k['changed_state']} | {k['detected']} | "
            f"{k['recovered']} |"
        )
    changed = sum(k["changed_state"] for k in f["by_kind"].values())
    rows.append(f"| **all** | {f['injected']} | {changed} | {f['detected']} | {f['recovered']} |")
    s = results["summary"]
    return [
        *rows,
        "",
        f"Tasks reaching their goal: {s['tasks_succeeded']}/{s['tasks']}; silent (reported a "
        f"success but the real final state is not the goal, or a state change nobody noticed): "
        f"{f['silent']}; retries {s['retries']}, re-plans {s['replans']}.",
    ]


def ablation_table(ablation: dict[str, Any]) -> list[str]:
    """One row per shape source of an ``ablation.json``."""
    rows = [
        "| shapes | tasks | actions at the first attempt | shape fallbacks | own shapes | "
        "robot time per task | vs `policy` | TCP path per task | peak height per movement | "
        "smallest clearance per movement |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]

    def median(row: dict[str, Any] | None) -> float | None:
        stat = (row or {}).get("robot_time_s") or {}
        return stat.get("median")

    base = median(next((r for r in ablation["rows"] if r["shapes"] == "policy"), None))
    for r in ablation["rows"]:
        own = "–" if r.get("own_shapes") is None else f"{100 * r['own_shapes']:.0f} %"
        mine = median(r)
        versus = "–" if base is None or mine is None else f"{100 * (mine / base - 1):+.1f} %"
        rows.append(
            f"| `{r['shapes']}` | {r['tasks_succeeded']}/{r['tasks']} | "
            f"{r['first_attempt_success']}/{r['actions']} | {r['shape_fallbacks']} | {own} | "
            f"{_seconds(r.get('robot_time_s'))} | {versus} | "
            f"{_metres(r.get('tcp_path_length_m'))} | "
            f"{_metres(r.get('peak_height_m'), 100, 'cm')} | "
            f"{_metres(r.get('min_clearance_m'), 1000, 'mm')} |"
        )
    return rows


def training_table(train: dict[str, Any]) -> list[str]:
    sec = train["seconds"]
    q, qn = train["quality"], train["quality_network_only"]
    return [
        "| stage | dmptamp | thesis (Table 3.3) |",
        "| --- | --- | --- |",
        f"| demonstration | {sec['demonstration']:.4f} s | 0.02 s |",
        f"| PI², ten shapes | {sec['pi2']:.2f} s | 241 s |",
        f"| network | {sec['policy']:.2f} s | 279 s |",
        f"| total (in process) | {sec['total']:.2f} s | 520 s |",
        "",
        f"PI² updates per run (r_L = 0.1 … 1.0): {train['updates_per_run']} "
        f"(thesis: {train['thesis_updates_per_run']}); {train['n_training_samples']} training "
        "samples.",
        f"Quality bar (held-out pairs, |Δr_c| ≤ {q['rc_tolerance']}, d_g < "
        f"{100 * q['goal_tolerance']:.1f} %): policy max |Δr_c| = {q['max_rc_error']:.1e}, "
        f"max d_g = {100 * q['max_goal_error']:.1e} % ({'passed' if q['passed'] else 'FAILED'}); "
        f"the bare network alone (its bar |Δr_c| ≤ {qn['rc_tolerance']}): max |Δr_c| = "
        f"{qn['max_rc_error']:.3f}, max d_g = {100 * qn['max_goal_error']:.2f} % "
        f"({'passed' if qn['passed'] else 'not passed'}).",
    ]


def _lower_bound(row: dict[str, Any] | None) -> str:
    """ "≥ " when a task of the row stopped at its time limit (its time is a lower bound)."""
    return "≥ " if row is not None and row.get("n_timeouts", 0) else ""


def _median(row: dict[str, Any], key: str) -> str:
    """A row's median of ``key`` to two decimals ("–" where an older file lacks it)."""
    value = (row.get(key) or {}).get("median")
    return "–" if value is None else f"{value:.2f}"


def comparison_table(compare: dict[str, Any]) -> list[str]:
    """One line per plan length and system: online compute, its task / motion split, robot time,
    TCP path length, success, and the system's online compute over each dmptamp row's."""
    rows_in = compare["rows"]
    by = {(r["system"], r["plan_length"]): r for r in rows_in}
    lengths = sorted({r["plan_length"] for r in rows_in})
    present = {r["system"] for r in rows_in}
    order = [s for s in compare.get("settings", {}).get("systems", []) if s in present]
    systems = order + sorted(present - set(order))
    refs = [s for s in systems if s.startswith("dmptamp")]
    head = " | ".join(f"online / {s}" for s in refs)
    rows = [
        "| plan length | system | online compute [s] | task / motion [s] | robot time [s] | "
        f"TCP path [m] | success | {head} |",
        "|" + " --- |" * (7 + len(refs)),
    ]
    for n in lengths:
        for system in systems:
            r = by.get((system, n))
            if r is None:
                continue
            bound = _lower_bound(r)
            quotients = []
            for ref in refs:
                own = by.get((ref, n))
                quotients.append(
                    f"{bound}{r['total_s']['median'] / own['total_s']['median']:.0f}×"
                    if system not in refs and own and own["total_s"]["median"]
                    else "–"
                )
            # robot time and path length of a row where no task reached the goal compare nothing
            moved = r["success_rate"] > 0
            rows.append(
                f"| {n} | {system} | {bound}{r['total_s']['median']:.3f} | "
                f"{r['task_s']['median']:.3f} / {r['motion_s']['median']:.3f} | "
                f"{_median(r, 'robot_time_s') if moved else '–'} | "
                f"{_median(r, 'tcp_path_length_m') if moved else '–'} | "
                f"{100 * r['success_rate']:.0f} % | {' | '.join(quotients)} |"
            )
    return rows


def shared_part_line(compare: dict[str, Any], plan_length: int = 8) -> list[str]:
    """Where dmptamp's online compute goes at ``plan_length`` moves, and what that bounds: with
    its motion generation free, the classical row could be at most (its online compute) /
    (dmptamp's task planning + the rest) times slower. Empty without both rows there."""
    by = {(r["system"], r["plan_length"]): r for r in compare["rows"]}
    ours, theirs = by.get(("dmptamp", plan_length)), by.get(("classical", plan_length))
    if ours is None or theirs is None:
        return []
    task, motion = ours["task_s"]["median"], ours["motion_s"]["median"]
    rest = ours["integration_s"]["median"]
    if task + rest <= 0:
        return []
    bound = theirs["total_s"]["median"] / (task + rest)
    return [
        f"Where dmptamp's online compute goes at {plan_length} moves (medians): task planning "
        f"{1e3 * task:.1f} ms, motion generation {1e3 * motion:.1f} ms, the rest "
        f"(observations, checks, the executive's own work) {1e3 * rest:.1f} ms; the classical "
        f"row's rest is {1e3 * theirs['integration_s']['median']:.1f} ms. Even with motion "
        f"generation free, the classical row would be at most {bound:.0f}× slower than dmptamp "
        "here (its online compute over dmptamp's task planning + rest).",
        "",
    ]


def published_lines(compare: dict[str, Any]) -> list[str]:
    """The anchors that are not rerun here, one labelled line each (compare.json's
    ``published``)."""
    published = compare.get("published", {})
    out = []
    if published.get("task_s"):
        pairs = ", ".join(
            f"{v:g} s at {k} moves"
            for k, v in sorted(published["task_s"].items(), key=lambda kv: int(kv[0]))
        )
        motion = published.get("motion_s_range")
        span = f"; motion {motion[0]:g}–{motion[1]:g} s" if motion else ""
        out.append(
            f"- {published.get('label', 'IDTMP as published')}: task planning {pairs}{span}."
        )
    vamp = published.get("vamp")
    if vamp:
        out.append(
            f"- {vamp['label']}: {1e6 * vamp['median_planning_s']:.0f} µs median planning time "
            f"({1e6 * vamp['median_planning_with_simplification_s']:.0f} µs with simplification) "
            f"on {vamp['problems']}, {vamp['hardware']}; {vamp['source']}."
        )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demo", type=Path, default=Path("out/demo"))
    parser.add_argument("--train", type=Path, default=None, help="policy dir with train.json")
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    parser.add_argument(
        "--compare", type=Path, default=Path("out/compare"), help="a full comparison's --out"
    )
    parser.add_argument(
        "--ablation", type=Path, default=Path("out"), help="where out/ablate-<experiment> are"
    )
    parser.add_argument(
        "--bench", type=Path, default=Path("out/bench"), help="where benchmarks write figures"
    )
    args = parser.parse_args(argv)
    train = read_json((args.train or cache_dir()) / "train.json")
    block = [
        BEGIN,
        f"Produced by `make demo` then `make figures` ({platform.machine()}, "
        f"{len(os.sched_getaffinity(0))} cores, Python {platform.python_version()}); "
        "one run, seed 0, timings are wall-clock medians on a shared machine.",
        "",
        "**Offline training** (`dmptamp train`, defaults):",
        "",
        *training_table(train),
        "",
        "**The experiments** (`dmptamp demo`: 20 tasks each, the same policy; `mixed` is "
        "dmptamp's own, not the thesis's):",
        "",
        *experiments_table(args.demo),
        "",
        "\\* the thesis's motion generation alone (MATLAB), without IK or collision checks. "
        "Online compute is everything but simulated execution: encoding, policy, DMP rollout, IK, "
        "validation, observation, checks and task planning. The r_c range of all movements "
        "includes picks clipped to the trained range (tall cubes close by).",
        "",
    ]
    cold_path = args.bench / "cold_start.json"
    if cold_path.exists():
        cold = read_json(cold_path)
        block += [
            f"**Cold start** (`{cold['command']}`, {cold['machine']}; whole processes of "
            f"`{cold['run']}` on an empty kernel cache, the policy already trained): set-up's "
            f"`dmptamp warmup` {cold['warmup_s']:.0f} s, then the first run "
            f"{cold['first_run_s']:.0f} s and the second {cold['second_run_s']:.0f} s; the first "
            f"run without the warm-up {cold['first_run_without_warmup_s']:.0f} s.",
            "",
        ]
    faults_path = args.demo / "results_faults.json"
    if faults_path.exists():
        with_faults = read_json(faults_path)
        kinds = ",".join(with_faults["settings"]["faults"]["kinds"])
        block += [
            f"**Faults injected** (`dmptamp run --experiment standard --tasks "
            f"{with_faults['summary']['tasks']} --seed {with_faults['seed']} --faults {kinds}`, "
            "inside the demo; default rates, 1 mm observation noise):",
            "",
            *faults_table(with_faults),
            "",
        ]
    # bench_faults.py's figures: faults.json (its default seeds), then any faults-<seeds>.json
    fault_runs = sorted(args.bench.glob("faults*.json"), key=lambda p: (p.stem != "faults", p))
    for seeds_path in fault_runs:
        many = read_json(seeds_path)
        rate = 100 * many["recovered"] / max(many["injected"], 1)
        line = (
            f"Over several seeds (`{many['command']}`, the same faults): {many['reached']}/"
            f"{many['tasks']} tasks reached their goal, push/slip/block {many['recovered']}/"
            f"{many['injected']} recovered ({rate:.1f} %), silent {many['silent']}"
        )
        if many["not_reached"]:
            block += [f"{line}; the tasks that did not, with the executive's reason:", ""]
            block += [*[f"- {item}" for item in many["not_reached"]], ""]
        else:
            block += [f"{line}.", ""]
    compare_path = args.demo / "compare.json"
    if compare_path.exists():
        quick = read_json(compare_path)
        block += [
            "**Against the baselines** (`dmptamp compare --quick`, inside the demo: per task, "
            "medians; same scenes, robot, checker and machine, one run; `idtmp` = incremental Z3 "
            "+ RRT-Connect, `classical` = dmptamp's own task planner + the same RRT-Connect "
            "refinement, `classical-fd` = the same with Fast Downward; online compute includes "
            "task planning; robot time and TCP path length from the same time-optimal "
            "parameterisation for every system):",
            "",
            *comparison_table(quick),
            "",
            "Not rerun here, shown as published:",
            "",
            *published_lines(quick),
            "",
        ]
    for experiment in ("standard", "generalize", "mixed"):
        path = args.ablation / f"ablate-{experiment}" / "ablation.json"
        if not path.exists():
            continue
        ablation = read_json(path)
        block += [
            f"**Shape sources on `{experiment}`** (`dmptamp ablate --experiment {experiment} "
            f"--tasks {ablation['tasks']} --seed {ablation['seed']} --out "
            f"{args.ablation / f'ablate-{experiment}'}`; the same tasks for every source; medians "
            "with (min–max); own shapes: executed movements whose shape came from the source "
            "itself, not from a fallback to the policy's):",
            "",
            *ablation_table(ablation),
            "",
        ]
    full_path = args.compare / "compare.json"
    if full_path.exists():
        full = read_json(full_path)
        settings = full.get("settings", {})
        lengths = sorted(settings.get("plan_lengths", []))
        contiguous = lengths == list(range(lengths[0], lengths[-1] + 1)) if lengths else False
        span = f"{lengths[0]}-{lengths[-1]}" if contiguous else ",".join(map(str, lengths)) or "?"
        block += [
            f"**The full comparison** (`dmptamp compare --plan-lengths {span} --seeds "
            f"{settings.get('seeds', '?')} --out {args.compare}`, medians over the seeds, one "
            "run; a baseline task stopped at its time limit counts as not ok, and its time, the "
            "limit, is a lower bound):",
            "",
            *comparison_table(full),
            "",
            *shared_part_line(full),
        ]
        if not compare_path.exists():
            block += ["Not rerun here, shown as published:", "", *published_lines(full), ""]
    block.append(END)
    text = args.readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        print(f"{args.readme}: no {BEGIN} ... {END} block", file=sys.stderr)
        return 2
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    atomic_write_text(args.readme, head + "\n".join(block) + tail)
    print(f"updated the figures block of {args.readme}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
