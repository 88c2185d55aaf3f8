"""Online compute per action, stage by stage, before and after; and the floor the kernels set.

    .venv/bin/python benchmarks/bench_online.py [--tasks 20] [--seed 0] [--before DIR]

1. The standard experiment's tasks (``dmptamp run --experiment standard``'s, the same solver and
   default policy), solved in MuJoCo: per action the median of every online stage
   (``dmptamp.tamp.records``: every stage but ``timing``, ``metrics``, ``execute``) and of their
   sum, ``online_compute_per_action_s``; the target is a median <= 0.2 ms. "outside the kernel"
   is the median per action of the stages outside the movement's compiled call (observe,
   encode, check): what they leave of the target for the two movements themselves. With
   ``--before DIR`` (a worktree of an earlier commit, e.g. ``git worktree add /tmp/wt-old
   <commit>``) the same tasks are solved first by that tree's code (this script again, its
   ``PYTHONPATH`` set to ``DIR/src``) and the two are printed side by side, with
   ``World.is_valid`` (what the IDTMP-style baseline calls thousands of times per query).
2. The floor: the compiled kernels of one pick and one place (shape, IK and sweep bounds, the
   check's context, the validation loop; the observation; the encoder) timed alone in a tight
   loop, warm, and the same calls made once after 30 ms of an idle spin, which on this machine
   is enough for the caches to be cold again (as inside the executive, where every movement's
   online compute follows ~0.1 s of simulated execution).
3. The cold cost against the work: the compiled IK with its sweep bounds (what the ``ik`` stage
   runs) on one pick path of 200 waypoints and on every 2nd, 4th and 8th of them, warm and once
   after the same idle, the four taking turns. If being cold cost a fixed amount per call
   rather than a share of the work, fewer waypoints would shorten the warm call by as much as
   the cold one, and the difference (cold - warm) would stay the same.
4. What makes the work cold: the same few lines of the executive's own Python (a stage timer,
   a movement record, a ``dataclasses.replace`` of it, one timed stage) run right after each of
   nothing, a 30 ms idle spin (which touches no memory), a pass over 8 MB of memory (which
   evicts this process's data from the caches, in ~1 ms), and one simulated movement (the
   executive's case), then again at once. Part 1's "between the stages" row is that Python
   inside the executive: per action, online compute that is no stage (the task's
   ``integration_s`` less its observe and check stages, over its actions; median over tasks).

Medians; timing on a shared machine is noisy, so compare within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

ONLINE = ("observe", "encode", "policy", "rollout", "ik", "validate", "check")
#: The online stages outside the movement's compiled call (World.ground).
OUTSIDE = ("observe", "encode", "check")


def executive(n_tasks: int, seed: int) -> dict[str, Any]:
    """Per-action stage medians of the standard experiment's first ``n_tasks`` tasks [s]."""
    from dmptamp.bench.experiments import make_tasks, run_specs
    from dmptamp.policy import default_policy
    from dmptamp.tamp import DmpTampSolver
    from dmptamp.tamp.records import MOTION_STAGES

    res = run_specs(
        "standard", make_tasks("standard", n_tasks, seed), DmpTampSolver(default_policy())
    )
    data = res.to_dict()
    actions = [a for t in data["tasks"] for a in t["actions"]]
    out: dict[str, Any] = {s: statistics.median(a["stages_s"][s] for a in actions) for s in ONLINE}
    out["online per action"] = statistics.median(a["online_s"] for a in actions)
    out["outside the kernel"] = statistics.median(
        sum(a["stages_s"][s] for s in OUTSIDE) for a in actions
    )
    out["online per task"] = statistics.median(t["online_compute_s"] for t in data["tasks"])
    # a task's integration_s: its online stages outside motion generation, and what is no stage
    timed = [k for k in ONLINE if k not in MOTION_STAGES]
    out["between the stages"] = statistics.median(
        (t["integration_s"] - sum(a["stages_s"][k] for a in t["actions"] for k in timed))
        / len(t["actions"])
        for t in data["tasks"]
        if t["actions"]
    )
    s = data["summary"]
    out["first attempt"] = f"{s['first_attempt_success']}/{s['actions']}"
    out["shape fallbacks"] = s["shape_fallbacks"]
    out["is_valid"] = is_valid_cost()
    return out


def is_valid_cost() -> float:
    """Median of World.is_valid on configurations near the cubes [s]."""
    from dmptamp.sim import World
    from dmptamp.sim.motions import arch_path

    world = World()
    obs = world.observe()
    cube = obs.cubes["cube3"]
    qs = world.ik(arch_path(obs.tip, cube.pos, 0.07), cube.yaw).qs
    times = []
    for q in np.tile(qs, (5, 1)):
        t0 = time.perf_counter()
        world.is_valid(q)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _spin(seconds: float) -> None:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        pass


def _once(fn: Callable[[], object], gap: float = 0.0) -> float:
    """One call of ``fn`` [s], after ``gap`` seconds of an idle spin if ``gap``."""
    if gap:
        _spin(gap)
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _median(fn: Callable[[], object], n: int, gap: float = 0.0) -> float:
    return statistics.median(_once(fn, gap) for _ in range(n))


def floor() -> dict[str, tuple[float, float]]:
    """(warm, cold) medians per piece of one action's compiled work [s]."""
    from dmptamp.policy import default_policy
    from dmptamp.sim import World
    from dmptamp.sim import movement as mv
    from dmptamp.sim.motions import Motion, ground_motion
    from dmptamp.tamp.encode import encode_pick, encode_place_arrays

    policy = default_policy()
    packed = mv.pack_model(policy.inference_arrays())
    world = World()
    obs = world.observe()
    cube = obs.cubes["cube3"]
    pick = encode_pick(obs.tip, cube.pos, cube.height)
    lo, hi = policy.rc_range
    pick_shape = [(min(max(pick.rc, lo), hi), 1.0)]
    pick_yaws = (world.tip_yaw(), float(cube.yaw))
    motion = Motion.pick("cube3")

    def ground_pick() -> Any:
        return ground_motion(
            world, motion, obs.tip, cube.pos, pick_yaws, shapes=pick_shape, model=packed,
            q_start=obs.q,
        )  # fmt: skip

    out: dict[str, tuple[float, float]] = {}
    stages: dict[str, list[float]] = {k: [] for k in ("policy", "rollout", "ik", "validate")}
    cold: dict[str, list[float]] = {k: [] for k in stages}
    for runs, gap in ((stages, 0.0), (cold, 0.03)):
        for _ in range(60 if gap else 300):
            if gap:
                _spin(gap)
            g = ground_pick()
            for k in runs:
                runs[k].append(getattr(g.stages, k))
    for k in stages:
        out[f"pick: {k} (in the kernel)"] = (
            statistics.median(stages[k]), statistics.median(cold[k])
        )  # fmt: skip
    out["pick: World.ground call"] = (_median(ground_pick, 300), _median(ground_pick, 60, 0.03))
    # a place from the grasp: execute the pick, grasp, then time the place's grounding
    g = ground_pick()
    assert g.qs is not None
    world.execute(g.qs, 1.0, pick_target="cube3")
    world.grasp()
    after = world.observe()
    goal = np.r_[world.cell_centre((2, 2)), world.table_height + cube.height / 2]
    place = encode_place_arrays(
        after.tip, goal, after.arrays.names, after.arrays.corners, after.arrays.heights,
        after.arrays.names.index("cube3"), np.random.default_rng(0),
        trained_rl=policy.trained_rl,
    )  # fmt: skip
    place_shape = [(min(max(place.rc, lo), hi), place.rl)]
    place_yaws = (world.tip_yaw(), world.tip_yaw() - float(cube.yaw))
    place_motion = Motion.place("cube3", (2, 2))

    def ground_place() -> Any:
        return ground_motion(
            world, place_motion, after.tip, goal, place_yaws, shapes=place_shape, model=packed,
            q_start=after.q,
        )  # fmt: skip

    out["place: World.ground call"] = (
        _median(ground_place, 300), _median(ground_place, 60, 0.03)
    )  # fmt: skip

    rng = np.random.default_rng(0)

    def encode() -> Any:
        return encode_place_arrays(
            after.tip, goal, after.arrays.names, after.arrays.corners, after.arrays.heights,
            after.arrays.names.index("cube3"), rng, trained_rl=policy.trained_rl,
        )  # fmt: skip

    out["place: encode"] = (_median(encode, 300), _median(encode, 60, 0.03))
    out["observe (the check's)"] = (_median(world.observe, 300), _median(world.observe, 60, 0.03))
    return out


def cold_vs_work() -> list[tuple[int, float, float]]:
    """(waypoints, warm, cold) medians of the IK-with-sweep-bounds kernel on one pick path
    thinned to every 1st, 2nd, 4th and 8th waypoint [s]."""
    from dmptamp.sim import World
    from dmptamp.sim import movement as mv
    from dmptamp.sim.motions import arch_path
    from dmptamp.sim.topdown import topdown_path_steps

    world = World()
    obs = world.observe()
    cube = obs.cubes["cube3"]
    path = np.ascontiguousarray(arch_path(obs.tip, cube.pos, 0.07), dtype=float)
    k = world._g_consts  # the constants the movement path passes (World._setup_grounding)
    lo, hi = k[mv.K_LO : mv.K_LO + 6].copy(), k[mv.K_HI : mv.K_HI + 6].copy()
    tcp, base_p = k[mv.K_TCP : mv.K_TCP + 3].copy(), k[mv.K_BASE_P : mv.K_BASE_P + 3].copy()
    extent = k[mv.K_EXTENT : mv.K_EXTENT + 5].copy()
    q0 = np.ascontiguousarray(obs.q, dtype=float)
    yaw0, yaw1 = world.tip_yaw(), float(cube.yaw)
    solvers = []
    for every in (1, 2, 4, 8):
        tips = np.ascontiguousarray(path[::every])

        def solve(tips: np.ndarray = tips) -> Any:
            qs, _, failed = topdown_path_steps(
                tips, yaw0, yaw1, tcp, base_p, q0, lo, hi, float(k[mv.K_MAX_STEP]), extent
            )
            assert failed < 0, "the pick path has no IK branch"
            return qs

        solve()
        solvers.append((len(tips), solve))
    # the lengths take turns, so that each round sees all of them in the same machine state
    warm: dict[int, list[float]] = {n: [] for n, _ in solvers}
    cold: dict[int, list[float]] = {n: [] for n, _ in solvers}
    for runs, rounds, gap in ((warm, 300, 0.0), (cold, 150, 0.03)):
        for _ in range(rounds):
            for n, solve in solvers:
                runs[n].append(_once(solve, gap))
    return [(n, statistics.median(warm[n]), statistics.median(cold[n])) for n, _ in solvers]


def _bookkeeping() -> object:
    """A few lines of the executive's own Python between two stages."""
    import dataclasses

    from dmptamp.tamp.records import MovementRecord, MovementStatus, StageTimer

    timer = StageTimer()
    record = MovementRecord(kind="pick", status=MovementStatus.SUCCESS, inputs=(0.1, 0.2), l_d=0.3)
    record = dataclasses.replace(record, message="")
    with timer("observe"):
        pass
    return timer.times(), record


def what_makes_it_cold() -> list[tuple[str, float, float]]:
    """(what ran before, first, again) medians of :func:`_bookkeeping` [s]."""
    from dmptamp.sim import World
    from dmptamp.sim.motions import arch_path

    world = World()
    obs = world.observe()
    above = obs.cubes["cube3"].pos + np.array([0.0, 0.0, 0.05])
    ik = world.ik(arch_path(obs.tip, above, 0.07), world.tip_yaw())
    assert ik.i_failed is None and len(ik.qs), f"the benchmark's movement has no IK: {ik.message}"
    start = world.snapshot()
    memory = np.zeros(1 << 20)  # 8 MB

    def movement() -> None:
        world.restore(start)
        world.execute(ik.qs, 0.1)

    def sweep() -> None:
        memory[::8] += 1.0  # one double per 64-byte line

    before: list[tuple[str, Callable[[], object]]] = [
        ("nothing", lambda: None),
        ("a 30 ms idle spin", lambda: _spin(0.03)),
        ("a pass over 8 MB", sweep),
        ("one simulated movement", movement),
    ]
    first: dict[str, list[float]] = {k: [] for k, _ in before}
    again: dict[str, list[float]] = {k: [] for k, _ in before}
    _bookkeeping()
    for _ in range(60):  # the cases take turns
        for name, fn in before:
            fn()
            first[name].append(_once(_bookkeeping))
            again[name].append(_once(_bookkeeping))
    return [(k, statistics.median(first[k]), statistics.median(again[k])) for k, _ in before]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--before", type=Path, help="a worktree of the earlier commit")
    parser.add_argument("--json", action="store_true", help="print the executive's figures only")
    args = parser.parse_args()
    if args.json:
        print(json.dumps(executive(args.tasks, args.seed)))
        return
    load = os.getloadavg()
    print(
        f"{platform.machine()}, {os.cpu_count()} cores (shared), Python "
        f"{platform.python_version()}, load average {load[0]:.1f}; medians, one run"
    )
    rows = {"after": executive(args.tasks, args.seed)}
    if args.before is not None:
        env = dict(os.environ, PYTHONPATH=str(args.before.resolve() / "src"))
        cmd = [
            sys.executable,
            __file__,
            "--json",
            "--tasks",
            str(args.tasks),
            "--seed",
            str(args.seed),
        ]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        rows = {"before": json.loads(done.stdout.strip().splitlines()[-1]), **rows}
    print(f"\n== 1. the standard experiment, {args.tasks} tasks (seed {args.seed}), per action")
    print("  stage              " + "".join(f"{k:>12}" for k in rows))
    keys = (*ONLINE, "online per action", "outside the kernel", "between the stages")
    for key in (*keys, "online per task", "is_valid"):
        cells = "".join(f"{1e3 * r[key]:>9.3f} ms" for r in rows.values())
        ratio = ""
        if "before" in rows and rows["after"][key] > 0:
            ratio = f"   {rows['before'][key] / rows['after'][key]:5.1f}x"
        print(f"  {key:<19}{cells}{ratio}")
    for key in ("first attempt", "shape fallbacks"):
        print(f"  {key:<19}" + "".join(f"{r[key]!s:>12}" for r in rows.values()))
    print("  target: online per action <= 0.200 ms (median)")
    print("\n== 2. the floor: one action's compiled work alone, warm / once after a 30 ms idle")
    for key, (warm, cold) in floor().items():
        print(f"  {key:<30} {1e6 * warm:8.1f} us   {1e6 * cold:8.1f} us")
    print("\n== 3. the cold cost against the work: IK + sweep bounds of one pick path, thinned")
    print("  waypoints      warm      cold   cold - warm")
    for n, warm, cold in cold_vs_work():
        print(f"  {n:>9} {1e6 * warm:6.1f} us {1e6 * cold:6.1f} us   {1e6 * (cold - warm):6.1f} us")
    print("\n== 4. what makes it cold: a few lines of the executive's Python, first and again")
    print("  right after                first     again   first / again")
    for name, first, again in what_makes_it_cold():
        print(f"  {name:<24} {1e6 * first:6.1f} us {1e6 * again:6.1f} us   {first / again:6.1f}x")


if __name__ == "__main__":
    main()
