"""Speed of the simulated world per movement: IK, collision validation, physics.

    .venv/bin/python benchmarks/bench_sim.py

Targets (issue 3): per movement, IK of a 200-waypoint trajectory <= 2 ms, its validation <= 2 ms,
simulating a 2 s movement <= 0.5 s wall; a whole 8-action task (16 movements) has an online
budget of 50 ms for IK + validation. Prints medians (the machine is shared: compare ratios).
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from dmptamp.sim import SceneConfig, SimSettings, Status, World
from dmptamp.sim.motions import arch_path


def median_ms(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def audit_clearance(world: World, qs: np.ndarray, kwargs: dict) -> tuple[int, int, float, int]:
    """Configurations of ``qs`` where mj_geomDistance finds a robot/environment pair (not an
    allowed one) nearer, by > 0.1 mm within the look-ahead, than the checker's contacts report,
    the worst excess [m], and how many of them hide a pair within the safety margin."""
    import mujoco

    world.validate(qs, **kwargs)  # sets up the checker (proxy, contact bits) for this path
    m, d = world._check_model, world._check_data
    robot = [int(g) for g in world._active_robot]
    env = [g for g in world._env_set if m.geom_conaffinity[g]]
    # the contacts a movement may make (pick target, held cube on the table) are left out
    allowed = {frozenset((world._proxy, world._table))}
    target = kwargs.get("pick_target")
    if target is not None:
        allowed |= {frozenset((r, world._cube_geom[target])) for r in robot}
    n_bad, worst, n_hidden = 0, 0.0, 0
    margin = world.settings.sweep_margin
    for q in qs[::4]:
        d.qpos[world._arm_qpos] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        seen: dict[frozenset[int], float] = {}
        con = d.contact
        for a, b, x in zip(
            con.geom1[: d.ncon], con.geom2[: d.ncon], con.dist[: d.ncon], strict=True
        ):
            key = frozenset((int(a), int(b)))
            seen[key] = min(seen.get(key, 1.0), float(x))
        excess, hidden = 0.0, False
        for r in robot:
            for e in env:
                if frozenset((r, e)) in allowed:
                    continue
                true = mujoco.mj_geomDistance(m, d, r, e, 0.05, None)
                if true < 0.05 - 1e-6:
                    got = seen.get(frozenset((r, e)), 0.05)
                    excess = max(excess, got - true)
                    hidden = hidden or (true < margin <= got - 1e-4)
        if excess > 1e-4:
            n_bad += 1
            worst = max(worst, excess)
            n_hidden += hidden
    return len(qs[::4]), n_bad, worst, n_hidden


def main() -> None:
    t0 = time.perf_counter()
    World(SceneConfig())
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    world = World(SceneConfig())
    rebuild_s = time.perf_counter() - t0
    obs = world.observe()
    cube = obs.cubes["cube3"]
    pick_tips = arch_path(obs.tip, cube.pos, 0.07)
    pick = world.ik(pick_tips, cube.yaw)
    assert pick.status is Status.SUCCESS

    print(
        f"world build: {build_s * 1000:.0f} ms first (compile), {rebuild_s * 1000:.0f} ms again "
        "(cached models, copy + settle)"
    )
    ik_ms = median_ms(lambda: world.ik(pick_tips, cube.yaw), 200)
    val_pick_ms = median_ms(lambda: world.validate(pick.qs, pick_target="cube3"), 200)
    n_pick = world.validate(pick.qs, pick_target="cube3").n_checked

    # execute the pick for real, grasp, then time the place movement's IK and validation
    ex = world.execute(pick.qs, 2.0, pick_target="cube3")
    walls = [ex.wall_s]
    rtf = [ex.sim_s / ex.wall_s]
    assert world.grasp().status is Status.SUCCESS
    goal = np.r_[world.cell_centre((2, 2)), world.table_height + 0.02]
    place_tips = arch_path(world.tip_position(), goal, 0.09)
    place = world.ik(place_tips, 0.0)
    assert place.status is Status.SUCCESS
    ik_place_ms = median_ms(lambda: world.ik(place_tips, 0.0), 200)
    val_place_ms = median_ms(lambda: world.validate(place.qs, place_cell=(2, 2)), 200)
    n_place = world.validate(place.qs, place_cell=(2, 2)).n_checked
    snap = world.snapshot()
    for _ in range(5):
        world.restore(snap)
        ex = world.execute(place.qs, 2.0)
        assert ex.status is Status.SUCCESS, ex
        walls.append(ex.wall_s)
        rtf.append(ex.sim_s / ex.wall_s)

    print(
        f"IK, 200 waypoints (analytic_ur5e):  pick {ik_ms:.2f} ms, place {ik_place_ms:.2f} ms"
        "   [target <= 2 ms]"
    )
    print(
        f"validation, 200 waypoints:          pick {val_pick_ms:.2f} ms ({n_pick} configs), "
        f"place {val_place_ms:.2f} ms ({n_place} configs)   [target <= 2 ms]"
    )
    wall = statistics.median(walls)
    print(
        f"execute a 2 s movement (+0.2 s settle): {wall * 1000:.0f} ms wall, real-time factor "
        f"{statistics.median(rtf):.1f}x   [target <= 500 ms]"
    )
    per_movement = (ik_ms + ik_place_ms) / 2 + (val_pick_ms + val_place_ms) / 2
    print(f"16 movements, IK + validation: {16 * per_movement:.1f} ms   [online budget 50 ms]")
    observe_ms = median_ms(world.observe, 200)
    valid_us = 1000 * median_ms(lambda: world.is_valid(place.qs[100]), 500)
    print(f"observe (poses + symbolic state): {observe_ms:.2f} ms; is_valid: {valid_us:.0f} us")

    # Audit of the clearance the validation trusts: MuJoCo's contacts (within the 5 cm
    # look-ahead) against mj_geomDistance for every robot/environment geom pair.
    for label, qs, kwargs in (
        ("pick", pick.qs, {"pick_target": "cube3"}),
        ("place", place.qs, {"place_cell": (2, 2)}),
    ):
        n_cfg, n_bad, worst, n_hidden = audit_clearance(world, qs, kwargs)
        print(
            f"clearance audit, {label}: {n_bad}/{n_cfg} configurations have a pair nearer than "
            f"the contacts report (worst {1000 * worst:.1f} mm; {n_hidden} hide a pair within "
            "the safety margin)"
        )

    # mink (differential IK) on the same pick path, for the choice of the default solver
    mink_world = World(SceneConfig(), SimSettings(ik_solver="mink"))
    t1 = time.perf_counter()
    res = mink_world.ik(pick_tips, cube.yaw)
    mink_ms = (time.perf_counter() - t1) * 1000
    print(
        f"IK, 200 waypoints (mink): {mink_ms:.0f} ms, {res.status.value} "
        f"(analytic is {mink_ms / ik_ms:.0f}x faster)"
    )


if __name__ == "__main__":
    main()
