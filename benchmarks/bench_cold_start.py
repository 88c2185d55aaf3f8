"""Cold start: the first and second run of a fresh checkout, as a new user meets them.

A fresh checkout has no compiled kernels (numba caches them in ``__pycache__`` beside the
sources). This script points numba at an empty cache directory (``NUMBA_CACHE_DIR``) so that the
checkout looks fresh without touching its real cache, then times whole processes:

* ``warmup``: ``dmptamp warmup`` — what ``make`` runs at set-up (compiles every kernel of the
  online path by solving one standard task);
* ``first run``: ``dmptamp run --experiment standard --tasks 1`` right after it, as the first run
  after ``make`` is;
* ``second run``: the same command again;
* ``first run without warmup``: the same command on another empty cache (a checkout set up
  without ``make``).

The shape policy comes from the default cache (trained once per formulation, see
``dmptamp train``); its training time is not part of these figures. Writes the figures to
``out/bench/cold_start.json`` (atomically; ``make figures`` puts them into the README).

Usage: ``.venv/bin/python benchmarks/bench_cold_start.py [--out out/bench/cold_start.json]``
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dmptamp.io import write_json

RUN = ["-m", "dmptamp", "run", "--experiment", "standard", "--tasks", "1", "--no-progress"]


def timed(args: list[str], cache: Path, out: Path) -> float:
    """Wall time of ``python args`` with numba's cache at ``cache`` [s]; raises on failure."""
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(cache),
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, *args], env=env, cwd=out, capture_output=True, text=True, check=False
    )
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench/cold_start.json"))
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for name in ("made", "bare", "work"):
            (root / name).mkdir()
        run = [*RUN, "--out", str(root / "work" / "run")]
        figures = {
            "warmup_s": timed(["-m", "dmptamp", "warmup"], root / "made", root / "work"),
            "first_run_s": timed(run, root / "made", root / "work"),
            "second_run_s": timed(run, root / "made", root / "work"),
            "first_run_without_warmup_s": timed(run, root / "bare", root / "work"),
        }
    result = {
        "command": "benchmarks/bench_cold_start.py",
        "machine": (
            f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
        ),
        "run": "dmptamp run --experiment standard --tasks 1",
        **figures,
    }
    for key, value in figures.items():
        print(f"{key:28s} {value:7.1f} s")
    print(
        f"first / second run after warmup: {figures['first_run_s'] / figures['second_run_s']:.2f}"
    )
    write_json(args.out, result)
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
