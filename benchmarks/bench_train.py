"""Benchmark of ``dmptamp train`` (defaults: ten PI² runs to r_c = 1, network fit, checks, plot).

Prints the whole-process wall time (median of several runs; target <= 10 s, thesis 520 s), the
stage breakdown from train.json, PI² updates per second, an arithmetic floor of one PI² update
(the multiply-adds it needs at this machine's measured matmul throughput) and how far from it we
are, and the on-line cost of ``ShapePolicy.predict`` / ``rollout``.

Run: .venv/bin/python benchmarks/bench_train.py [--runs N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

THESIS_TOTAL_S = 520.0  # thesis Table 3.3: demonstration 0.02 s + PI² 241 s + network 279 s


def whole_process(n_runs: int) -> tuple[list[float], list[dict]]:
    """Wall time of ``dmptamp train`` as a fresh process, and each run's train.json."""
    exe = Path(sys.executable).with_name("dmptamp")
    walls, summaries = [], []
    for i in range(n_runs):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "train"
            t0 = time.perf_counter()
            subprocess.run(
                [str(exe), "train", "--out", str(out), "--no-progress"],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            walls.append(time.perf_counter() - t0)
            summaries.append(json.loads((out / "train.json").read_text()))
        print(f"  run {i + 1}: {walls[-1]:.2f} s", flush=True)
    return walls, summaries


def import_seconds(module: str, n: int = 3) -> float:
    """Median seconds to import ``module`` in a fresh interpreter that has numpy loaded."""
    code = (
        "import time, numpy; t = time.perf_counter(); "
        f"import {module}; print(time.perf_counter() - t)"
    )
    times = [
        float(
            subprocess.run(
                [sys.executable, "-c", code], capture_output=True, text=True, check=True
            ).stdout
        )
        for _ in range(n)
    ]
    return statistics.median(times)


def matmul_gflops() -> float:
    """Double-precision matmul throughput of one core (best of several repeats)."""
    from threadpoolctl import threadpool_limits

    a = np.random.default_rng(0).standard_normal((400, 400))
    n = 10
    with threadpool_limits(1):  # the PI² loop runs on one core; threads only add contention
        t = min(timeit.repeat(lambda: a @ a, number=n, repeat=7)) / n
    return 2 * 400**3 / t / 1e9


def update_floor(gflops: float) -> tuple[float, int]:
    """Arithmetic floor of one PI² update [s] and its flop count.

    One update rolls out K = 10 samples + the new mean in 2 learned dimensions: 11 x 2 x N x
    n_basis multiply-adds (N = 200, n_basis = 10), plus the cost (scope sums, checkpoint search,
    goal error: ~8 flops per step and rollout) and the weighted mean (K x 20).
    """
    k, n, nb = 10, 200, 10
    flops = 2 * (k + 1) * 2 * n * nb + 8 * (k + 1) * n + 2 * k * 2 * nb
    return flops / (gflops * 1e9), flops


def online_costs() -> dict[str, float]:
    """Median microseconds of predict and rollout of a freshly trained default policy."""
    from dmptamp.policy import train

    policy = train().policy
    start, goal = np.array([0.4, -0.1, 0.02]), np.array([0.55, 0.1, 0.02])
    high = np.array([0.3, 0.0, 0.4])
    out = {}
    for name, fn in {
        "predict": lambda: policy.predict(0.3, 0.5),
        "rollout (level)": lambda: policy.rollout(0.3, 0.5, start, goal),
        "rollout (from a higher start)": lambda: policy.rollout(0.3, 0.5, high, goal),
    }.items():
        n = 2000
        out[name] = statistics.median(timeit.repeat(fn, number=n, repeat=7)) / n * 1e6
    return out


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=5, help="whole-process runs (default 5)")
    args = parser.parse_args()

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"dmptamp train (defaults) as a whole process, {args.runs} runs:")
    walls, summaries = whole_process(args.runs)
    med = statistics.median(walls)
    print(
        f"  median {med:.2f} s (min {min(walls):.2f}, max {max(walls):.2f}); "
        "target <= 10 s, aim <= 5 s"
    )
    print(f"  thesis {THESIS_TOTAL_S:.0f} s -> {THESIS_TOTAL_S / med:.0f}x faster")

    print("stage breakdown (median over runs, in-process seconds):")
    for key in ("demonstration", "pi2", "policy", "total"):
        values = [s["seconds"][key] for s in summaries]
        print(f"  {key:<14} {statistics.median(values):8.3f} s")
    overhead = med - statistics.median(s["seconds"]["total"] for s in summaries)
    print(f"  {'rest':<14} {overhead:8.3f} s (interpreter, imports, plot, files)")
    sk, mpl, dm = (
        import_seconds(m)
        for m in (
            "sklearn.neural_network",
            "matplotlib.pyplot",
            "dmptamp.policy, dmptamp.commands.train",
        )
    )
    print(
        f"  imports (fresh interpreter, median of 3): scikit-learn {sk:.3f} s (inside the "
        f"'policy' stage), matplotlib {mpl:.3f} s, dmptamp {dm:.3f} s"
    )
    q, qn = summaries[0]["quality"], summaries[0]["quality_network_only"]
    print(
        f"held-out check ({q['n_checked']} pairs): policy max |r_c error| "
        f"{q['max_rc_error']:.2e}, max d_g {q['max_goal_error']:.2e} "
        f"({'pass' if q['passed'] else 'FAIL'}); bare network {qn['max_rc_error']:.4f}, "
        f"{qn['max_goal_error']:.3%} ({'pass' if qn['passed'] else 'fail'}); bar 0.02, 0.5 %"
    )

    updates = summaries[0]["updates_per_run"]
    n_updates = sum(updates)
    pi2_s = statistics.median(s["seconds"]["pi2"] for s in summaries)
    per_update = pi2_s / n_updates
    print(f"PI² updates per run: {updates} (thesis {summaries[0]['thesis_updates_per_run']})")
    print(
        f"PI² updates: {n_updates} in {pi2_s:.3f} s = {n_updates / pi2_s:,.0f} updates/s "
        f"({per_update * 1e6:.1f} us per update, 11 rollouts each)"
    )
    gflops = matmul_gflops()
    floor, flops = update_floor(gflops)
    print(
        f"floor: {flops:,} flops per update at {gflops:.1f} GFLOP/s (400x400 matmul, 1 core) = "
        f"{floor * 1e6:.2f} us -> measured is {per_update / floor:.0f}x the arithmetic floor "
        "(the rest is numpy call overhead on tiny arrays)"
    )
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("on-line cost of the policy (median):")
    for name, us in online_costs().items():
        print(f"  {name:<30} {us:7.1f} us")


if __name__ == "__main__":
    main()
