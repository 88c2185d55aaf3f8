"""Task-planning time: engines and searches on thesis-size tasks, and growth with plan length.

Prints medians of the whole planner call (model, parsing, grounding, search, validation) and of
the search alone as each engine reports it, for

1. 3x3 grid, 8 cubes, random design.md §2 tasks: every engine x mode (target: whole call <= 50 ms);
1b. the grounding cache (dmptamp.symbolic.grounding): whole call of 8-action tasks grounded
   afresh every call vs with parsed domain and ground operators reused, interleaved in one run;
   with the cache, the problem's PDDL text written and parsed vs the task grounded from its
   facts (the default), interleaved; and where the cached call's time goes;
2. the in-process engine's searches: satisficing: eager GBFS and lazy GBFS with preferred
   operators on pyperplan's hFF, and lazy GBFS on the bitmask form with the vectorised hFF
   (dmptamp.symbolic.strips, the default); optimal: eager A* with pyperplan's LM-cut and A*
   with deferred evaluation and the vectorised LM-cut (the default): time, evaluations, excess
   length over the optimum; and the library route, up-pyperplan via OneshotPlanner;
3. growth with optimal plan length 3..12 (3x3, 8 cubes), satisficing and optimal;
4. larger worlds: 4x4 with 15 cubes and 5x5 with 24 cubes (one free cell).

``--compare`` instead runs ``dmptamp compare --quick --seeds 3`` twice in this process, grounding
afresh on every call and then with the grounding cache (outputs in out/bench_plan_compare_*).

Run: .venv/bin/python benchmarks/bench_plan.py [--quick | --compare]
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

import dmptamp.symbolic.planner as planner
from dmptamp.symbolic import (
    grounding,
    optimal_plan_length,
    plan_task,
    random_task,
    task_with_plan_length,
)
from dmptamp.symbolic.pddl import DOMAIN_PDDL, problem_pddl


def med(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def run(tasks: list, mode: str, engine: str) -> dict[str, float]:
    whole, search, excess, evals = [], [], [], []
    for t in tasks:
        r = plan_task(t, mode=mode, engine=engine, timeout=60)
        if not r.solved:
            print(f"   !! {engine} {mode} on {t.name}: {r.status.value} ({r.message[:200]})")
            continue
        whole.append(r.planner_s)
        if r.search_s is not None:
            search.append(r.search_s)
        excess.append(len(r.actions) - optimal_plan_length(t))
        evals.append(r.stats.get("evaluated", 0))
    return {
        "whole": med(whole),
        "whole_max": max(whole),
        "search": med(search),
        "excess": float(np.mean(excess)),
        "evals": med(evals),
    }


def up_pyperplan(tasks: list) -> None:
    """The library route for comparison: up-pyperplan through unified-planning's OneshotPlanner."""
    import warnings

    from unified_planning.shortcuts import OneshotPlanner

    from dmptamp.symbolic.model import silence_credits, up_problem

    silence_credits()
    for name, params in (
        ("pyperplan", {"search": "gbf", "heuristic": "hff"}),
        ("pyperplan-opt", {"search": "astar", "heuristic": "lmcut"}),
    ):
        whole, lengths = [], []
        for t in tasks:
            t0 = time.perf_counter()
            with OneshotPlanner(name=name, params=params) as p, warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = p.solve(up_problem(t))
            whole.append(time.perf_counter() - t0)
            lengths.append(len(res.plan.actions) - optimal_plan_length(t))
        how = f"{params['search']}+{params['heuristic']} via OneshotPlanner"
        print(f"up {name:<10} whole {med(whole) * 1e3:6.1f} ms  ({how})  "
              f"excess length {np.mean(lengths):.2f}")  # fmt: skip


def cache_section(rng: np.random.Generator, n: int) -> None:
    """Grounding afresh vs the grounding cache on 8-action tasks, interleaved per task."""
    tasks = [task_with_plan_length(rng, 8) for _ in range(2 * n)]
    print(f"\n== 1b. grounding cache, {len(tasks)} tasks of optimal length 8 (3x3, 8 cubes), "
          "inprocess satisficing, interleaved")  # fmt: skip
    fresh, warm, cold_first = [], [], []
    grounding.clear_caches()
    for i, t in enumerate(tasks):
        planner.USE_GROUNDING_CACHE = False
        a = plan_task(t, engine="inprocess", timeout=60)
        planner.USE_GROUNDING_CACHE = True
        b = plan_task(t, engine="inprocess", timeout=60)
        assert a.steps == b.steps, "cached and fresh grounding gave different plans"
        fresh.append(a.planner_s)
        (cold_first if i == 0 else warm).append(b.planner_s)
    # with the cache: the problem's text written and parsed, or the task's facts (the default)
    via_text, via_facts = [], []
    from_facts = grounding.ground_cached
    for t in tasks:
        grounding.ground_cached = lambda *args, **kwargs: None  # a miss: the text route
        a = plan_task(t, engine="inprocess", timeout=60)
        grounding.ground_cached = from_facts
        b = plan_task(t, engine="inprocess", timeout=60)
        assert a.steps == b.steps, "the text and the facts routes gave different plans"
        via_text.append(a.planner_s)
        via_facts.append(b.planner_s)
    # where the cached call's time goes (same tasks, all cached now)
    text, parse, ground_, search = [], [], [], []
    for t in tasks:
        t0 = time.perf_counter()
        prob = problem_pddl(t)
        t1 = time.perf_counter()
        parsed = grounding.parse(DOMAIN_PDDL, prob)
        t2 = time.perf_counter()
        grounding.ground_problem(parsed)
        t3 = time.perf_counter()
        r = plan_task(t, engine="inprocess", timeout=60)
        text.append(t1 - t0)
        parse.append(t2 - t1)
        ground_.append(t3 - t2)
        search.append(r.search_s or 0.0)
    print(f"fresh grounding every call  whole med {med(fresh) * 1e3:6.2f} ms")
    print(f"grounding cache (warm)      whole med {med(warm) * 1e3:6.2f} ms  "
          f"(first call, cold: {cold_first[0] * 1e3:.2f} ms)")  # fmt: skip
    print(f"ratio fresh / cached: {med(fresh) / med(warm):.1f}x; plans identical on all tasks")
    print(f"cached, problem text written and parsed  whole med {med(via_text) * 1e3:6.2f} ms")
    print(f"cached, grounded from the task's facts   whole med {med(via_facts) * 1e3:6.2f} ms  "
          f"(the default; {med(via_text) / med(via_facts):.2f}x, plans identical)")  # fmt: skip
    print(f"cached call: problem text {med(text) * 1e3:.3f} ms, parse {med(parse) * 1e3:.3f} ms, "
          f"ground {med(ground_) * 1e3:.3f} ms, search {med(search) * 1e3:.3f} ms")  # fmt: skip
    print(f"cache: {grounding.cache_info()}")


def compare_both() -> None:
    """The whole system's online time per task with fresh grounding, then with the cache."""
    from dmptamp.cli import main as cli_main

    for use_cache in (False, True):
        planner.USE_GROUNDING_CACHE = use_cache
        grounding.clear_caches()
        print(f"== dmptamp compare --quick --seeds 3, USE_GROUNDING_CACHE={use_cache}", flush=True)
        out = f"out/bench_plan_compare_{'cached' if use_cache else 'fresh'}"
        cli_main(["compare", "--quick", "--seeds", "3", "--out", out])


def main() -> None:
    if "--compare" in sys.argv:
        compare_both()
        return
    quick = "--quick" in sys.argv
    n = 5 if quick else 15
    t0 = time.perf_counter()
    rng = np.random.default_rng(2021)
    plan_task(random_task(rng), engine="fast-downward")  # warm-up: imports, FD credits
    plan_task(random_task(rng), engine="inprocess")
    tasks = [random_task(rng, name=f"t{i}") for i in range(n)]
    lengths = [optimal_plan_length(t) for t in tasks]
    print(f"== 1. 3x3, 8 cubes, {n} random tasks (optimal lengths {min(lengths)}..{max(lengths)})")
    print(f"{'engine':<15}{'mode':<13}{'whole med':>11}{'whole max':>11}{'search med':>12}"
          f"{'excess len':>11}")  # fmt: skip
    rows = {}
    for engine in ("inprocess", "fast-downward", "auto"):
        for mode in ("satisficing", "optimal"):
            r = run(tasks, mode, engine)
            rows[engine, mode] = r
            print(f"{engine:<15}{mode:<13}{r['whole'] * 1e3:9.1f}ms{r['whole_max'] * 1e3:9.1f}ms"
                  f"{r['search'] * 1e3:10.2f}ms{r['excess']:11.2f}")  # fmt: skip
    ratio = (
        rows["fast-downward", "satisficing"]["whole"] / rows["inprocess", "satisficing"]["whole"]
    )
    print(f"ratio fast-downward / inprocess (satisficing, whole call): {ratio:.1f}x")

    cache_section(rng, n)

    print("\n== 2. in-process searches (hFF), same tasks")
    for search in ("gbfs", "lazy-gbfs", "lazy-gbfs-ff"):
        planner.SATISFICING_SEARCH = search
        r = run(tasks, "satisficing", "inprocess")
        print(f"{search:<13} whole {r['whole'] * 1e3:6.1f} ms  search {r['search'] * 1e3:6.1f} ms  "
              f"evaluations {r['evals']:5.0f}  excess length {r['excess']:.2f}")  # fmt: skip
    planner.SATISFICING_SEARCH = "lazy-gbfs-ff"
    for search in ("astar", "astar-lmcut"):
        planner.OPTIMAL_SEARCH = search
        r = run(tasks, "optimal", "inprocess")
        print(f"{search:<13} whole {r['whole'] * 1e3:6.1f} ms  search {r['search'] * 1e3:6.1f} ms  "
              f"evaluations {r['evals']:5.0f}  (optimal mode)")  # fmt: skip
    planner.OPTIMAL_SEARCH = "astar-lmcut"
    up_pyperplan(tasks)

    print("\n== 3. growth with optimal plan length (3x3, 8 cubes), median of whole call [ms]")
    per = 3 if quick else 5
    print(f"{'length':>6}{'auto sat':>11}{'search':>9}{'auto opt':>11}{'search':>9}"
          f"{'fd sat':>9}{'fd opt':>9}")  # fmt: skip
    for n_moves in range(3, 13):
        ts = [task_with_plan_length(rng, n_moves) for _ in range(per)]
        a, o = run(ts, "satisficing", "auto"), run(ts, "optimal", "auto")
        fs, fo = run(ts, "satisficing", "fast-downward"), run(ts, "optimal", "fast-downward")
        print(f"{n_moves:6d}{a['whole'] * 1e3:11.1f}{a['search'] * 1e3:9.2f}"
              f"{o['whole'] * 1e3:11.1f}{o['search'] * 1e3:9.2f}"
              f"{fs['whole'] * 1e3:9.1f}{fo['whole'] * 1e3:9.1f}")  # fmt: skip

    print("\n== 4. larger worlds (satisficing), median whole call and search [s]")
    for rows_, cols, cubes in ((4, 4, 15), (5, 5, 24), (6, 6, 35)):
        ts = [random_task(rng, rows_, cols, cubes) for _ in range(1 if quick or cubes > 30 else 3)]
        for engine in ("inprocess", "fast-downward"):
            r = run(ts, "satisficing", engine)
            opt = np.mean([optimal_plan_length(t) for t in ts])
            print(f"{rows_}x{cols} {cubes:2d} cubes {engine:<14} whole {r['whole']:7.3f} s  "
                  f"search {r['search']:7.3f} s  mean optimal length {opt:.1f}, "
                  f"excess {r['excess']:.2f}")  # fmt: skip
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
