"""The swept checker against MuJoCo's own geometry: its kinematics, its bounds, its soundness.

The reference throughout is the checker model (the robot's collision meshes as their bounding
boxes, the held cube as its box in the gripper) posed by MuJoCo's own ``mj_kinematics`` and
measured pair by pair with ``mj_geomDistance``, the table as the box it is.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from dmptamp.sim import SceneConfig, Status, World
from dmptamp.sim.kinematics import ur5e_frames
from dmptamp.sim.motions import arch_path
from dmptamp.sim.sweep import path_sweep_bounds
from dmptamp.sim.validation import PICK_ZONE, SLIDE, SWEEP_EXTENT, CheckContext


@pytest.fixture(scope="module")
def world() -> World:
    return World()


@pytest.fixture(scope="module")
def holding() -> World:
    """A world holding cube3 by a real grasp (the fingers closed on it)."""
    w = World()
    obs = w.observe()
    cube = obs.cubes["cube3"]
    pick = w.ik(arch_path(obs.tip, cube.pos, 0.07), cube.yaw)
    assert w.execute(pick.qs, 1.5, pick_target="cube3").status is Status.SUCCESS
    assert w.grasp().cube == "cube3"
    up = w.tip_position() + np.r_[0.0, 0.0, 0.06]
    lift = w.ik(np.linspace(w.tip_position(), up, 30), w.tip_yaw())
    assert w.execute(lift.qs, 1.0).status is Status.SUCCESS
    return w


def _posed(world: World, ctx: CheckContext, q: np.ndarray, d: mujoco.MjData) -> None:
    """The checker model at ``q`` in ``ctx`` by MuJoCo's own kinematics, into ``d``."""
    d.qpos[:] = ctx.qpos
    d.qpos[world.checker.qadr] = q
    mujoco.mj_kinematics(world.checker.model, d)


def _rand_configs(world: World, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Configurations whose TCP lies near the cubes and the table, any gripper yaw."""
    obs = world.observe()
    out = []
    while len(out) < n:
        cube = obs.cubes[world.cube_names[rng.integers(len(world.cube_names))]]
        tip = cube.pos + np.r_[rng.uniform(-0.09, 0.09, 2), rng.uniform(-0.01, 0.16)]
        ik = world.ik(tip[None], rng.uniform(-1.5, 1.5))
        if ik.status is Status.SUCCESS:
            out.append(ik.qs[0] + rng.normal(0.0, 0.02, 6))
    return out


@pytest.mark.parametrize("held", [None, "cube2"])
def test_own_kinematics_pose_every_checked_geom_as_mujoco_does(
    world: World, held: str | None
) -> None:
    ctx = world.check_context(held=held, lift_at_start=False)
    d = mujoco.MjData(world.checker.model)
    rng = np.random.default_rng(1)
    for q in [*_rand_configs(world, rng, 20), *rng.uniform(-3.0, 3.0, (20, 6))]:
        ids, poses = world.checker.robot_poses(q, ctx)
        _posed(world, ctx, q, d)
        np.testing.assert_allclose(poses[:, :3], d.geom_xpos[ids], atol=1e-12)
        np.testing.assert_allclose(poses[:, 3:], d.geom_xmat[ids], atol=1e-12)


def test_own_kinematics_follow_the_fingers_and_the_grasped_cube(holding: World) -> None:
    ctx = holding.check_context()
    assert ctx.held == "cube3"
    d = mujoco.MjData(holding.checker.model)
    for q in _rand_configs(holding, np.random.default_rng(2), 20):
        ids, poses = holding.checker.robot_poses(q, ctx)
        _posed(holding, ctx, q, d)
        np.testing.assert_allclose(poses[:, :3], d.geom_xpos[ids], atol=1e-12)
        np.testing.assert_allclose(poses[:, 3:], d.geom_xmat[ids], atol=1e-12)


def _surface_points(m: mujoco.MjModel, g: int, rng: np.random.Generator, n: int) -> np.ndarray:
    """Points on a box, capsule or cylinder geom's surface, in its own frame, shape (n, 3)."""
    size = m.geom_size[g]
    t = int(m.geom_type[g])
    if t == int(mujoco.mjtGeom.mjGEOM_BOX):
        pts = rng.uniform(-1.0, 1.0, (n, 3))
        axis = rng.integers(3, size=n)
        pts[np.arange(n), axis] = np.sign(pts[np.arange(n), axis])
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        return np.vstack([pts, corners]) * size
    r, h = size[0], size[1]
    ang = rng.uniform(0.0, 2 * np.pi, n)
    z = rng.uniform(-h, h, n)
    ring = np.c_[r * np.cos(ang), r * np.sin(ang), z]
    if t == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
        caps = rng.normal(size=(n, 3))
        caps = r * caps / np.linalg.norm(caps, axis=1, keepdims=True)
        caps[:, 2] += np.where(caps[:, 2] >= 0, h, -h)
        return np.vstack([ring, caps])
    rim = np.c_[r * np.cos(ang), r * np.sin(ang), np.where(z >= 0, h, -h)]
    return np.vstack([ring, rim])


def test_bounding_spheres_enclose_the_geoms_and_bound_the_distance_from_below(
    world: World,
) -> None:
    """The conservative model the checker prunes with: every robot geom's and cube's bounding
    sphere (radius ``geom_rbound``) encloses it, and the distance of a robot geom's sphere to a
    cube's box never exceeds the exact distance (mj_geomDistance)."""
    checker = world.checker
    m = checker.model
    rng = np.random.default_rng(3)
    ctx = world.check_context(held="cube2", lift_at_start=False)
    ids, _ = checker.active_geoms(True)
    cubes = [m.geom(n).id for n in world.cube_names if n != "cube2"]
    d = mujoco.MjData(m)
    for q in _rand_configs(world, rng, 10):
        _posed(world, ctx, q, d)
        for g in [*ids.tolist(), *cubes]:
            pts = _surface_points(m, g, rng, 64)
            assert np.linalg.norm(pts, axis=1).max() <= m.geom_rbound[g] + 1e-12
            if g in cubes:
                continue
            centre = d.geom_xpos[g]
            for e in cubes:
                local = d.geom_xmat[e].reshape(3, 3).T @ (centre - d.geom_xpos[e])
                over = np.maximum(np.abs(local) - m.geom_size[e], 0.0)
                lower = np.linalg.norm(over) - m.geom_rbound[g]
                exact = mujoco.mj_geomDistance(m, d, g, e, 10.0, None)
                assert lower <= exact + 1e-9


def _must_keep(world: World, ctx: CheckContext, qs0: np.ndarray) -> dict[str, object]:
    """What the reference leaves out: the contacts a movement makes on purpose (as
    World.validate documents them)."""
    m = world.checker.model
    d = mujoco.MjData(m)
    proxy = m.geom("held_proxy").id
    lift = ctx.lift_xy
    if ctx.held is not None and lift is None and ctx.lift_at_start:
        _posed(world, ctx, qs0, d)
        lift = d.geom_xpos[proxy][:2].copy()
    cell = None if ctx.place_cell is None else world.cell_centre(ctx.place_cell)
    return {"lift": lift, "cell": cell, "proxy": proxy, "half": world.cell_square_side / 2 + 0.005}


def _reference_nearest(
    world: World,
    ctx: CheckContext,
    q: np.ndarray,
    d: mujoco.MjData,
    rules: dict[str, object],
    slide: frozenset[int] = frozenset(),
) -> float:
    """The smallest exact distance at ``q`` of a robot geom (or the held cube) to the table or a
    cube, leaving out only the contacts allowed at ``q``; pairs whose bounding spheres are apart
    cannot touch and are skipped. ``slide``: cubes the held cube may be up to 2 SLIDE deep in
    while in its lift square (their distance counts 2 SLIDE further)."""
    checker = world.checker
    m = checker.model
    _posed(world, ctx, q, d)
    tcp = d.site_xpos[m.site("ur5e/gripper/pinch").id]
    skip = set()
    for name in (ctx.pick_target, ctx.released):
        if name is not None:
            pos = d.xpos[m.body(name).id]
            if math.hypot(tcp[0] - pos[0], tcp[1] - pos[1]) < PICK_ZONE:
                skip.add(m.geom(name).id)
    proxy = int(rules["proxy"])  # type: ignore[call-overload]
    proxy_in_zone = in_lift = False
    if ctx.held is not None:
        xy = d.geom_xpos[proxy][:2]
        for centre in (rules["lift"], rules["cell"]):
            if centre is not None:
                gap = np.abs(xy - np.asarray(centre)[:2]).max()
                inside = bool(gap < float(rules["half"]))  # type: ignore[arg-type]
                proxy_in_zone |= inside
                in_lift |= inside and centre is rules["lift"]
    env = [checker.table, *(m.geom(n).id for n in world.cube_names if n != ctx.held)]
    ids, _ = checker.active_geoms(ctx.held is not None)
    nearest = np.inf
    for g in ids.tolist():
        for e in env:
            if e in skip or (e == checker.table and g == proxy and proxy_in_zone):
                continue
            if e != checker.table:
                apart = np.linalg.norm(d.geom_xpos[g] - d.geom_xpos[e])
                if apart - m.geom_rbound[g] - m.geom_rbound[e] > 0.01:
                    continue
            dist = mujoco.mj_geomDistance(m, d, g, e, 1.0, None)
            if g == proxy and e in slide and in_lift:
                dist += 2 * SLIDE
            nearest = min(nearest, dist)
    return nearest


def _paths(world: World, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Joint paths near the cubes and the table: straight TCP lines through the grid's
    neighbourhood (some down to the table) and joint-space random walks."""
    obs = world.observe()
    out: list[np.ndarray] = []
    while len(out) < n:
        cube = obs.cubes[world.cube_names[rng.integers(len(world.cube_names))]]
        a = cube.pos + np.r_[rng.uniform(-0.08, 0.08, 2), rng.uniform(0.0, 0.14)]
        b = cube.pos + np.r_[rng.uniform(-0.12, 0.12, 2), rng.uniform(-0.02, 0.12)]
        yaw = rng.uniform(-1.2, 1.2)
        ik = world.ik(np.linspace(a, b, 25), np.linspace(yaw, yaw + rng.uniform(-0.5, 0.5), 25))
        if ik.status is not Status.SUCCESS:
            continue
        qs = ik.qs
        if len(out) % 3 == 2:  # a walk in joint space from the line's start
            qs = qs[0] + np.cumsum(rng.normal(0.0, 0.02, (20, 6)), axis=0)
            lo, hi = world.joint_limits[:, 0], world.joint_limits[:, 1]
            if ((qs < lo) | (qs > hi)).any():
                continue
        out.append(qs)
    return out


@pytest.mark.parametrize(
    "case",
    ["free", "held", "pick", "place", "released"],
)
def test_validation_never_passes_a_path_that_touches(
    world: World, holding: World, case: str
) -> None:
    """Seeded random paths near the cubes and the table, with and without a held cube and with
    each allowed-contact zone: no path the checker passes comes into contact anywhere along its
    joint-space interpolation (checked at 8 configurations per step), by MuJoCo's exact
    distances. Paths it rejects occur too (the test can fail)."""
    w = holding if case in ("held", "place") else world
    rng = np.random.default_rng(["free", "held", "pick", "place", "released"].index(case) + 10)
    d = mujoco.MjData(w.checker.model)
    n_passed = n_failed = 0
    nearest_passed = np.inf
    for qs in _paths(w, rng, 30):
        end_tip = w.tcp_positions(qs[-1:])[0]
        start_tip = w.tcp_positions(qs[:1])[0]
        obs = w.observe()
        near = min(
            (n for n in w.cube_names if n != w.held),
            key=lambda n: np.hypot(*(obs.cubes[n].pos[:2] - end_tip[:2])),
        )
        kwargs: dict[str, object] = {}
        if case == "pick":
            kwargs["pick_target"] = near
        elif case == "place":
            cell = min(w.config.cells, key=lambda c: np.hypot(*(w.cell_centre(c) - end_tip[:2])))
            kwargs["place_cell"] = cell
        elif case == "released":
            kwargs["released"] = min(
                (n for n in w.cube_names),
                key=lambda n: np.hypot(*(obs.cubes[n].pos[:2] - start_tip[:2])),
            )
        res = w.validate(qs, **kwargs)  # type: ignore[arg-type]
        if res.status is not Status.SUCCESS:
            n_failed += 1
            continue
        n_passed += 1
        ctx = w.check_context(**kwargs)  # type: ignore[arg-type]
        rules = _must_keep(w, ctx, qs[0])
        for i in range(len(qs) - 1):
            for u in np.linspace(0.0, 1.0, 8, endpoint=i == len(qs) - 2):
                q = qs[i] + u * (qs[i + 1] - qs[i])
                dist = _reference_nearest(w, ctx, q, d, rules)
                assert dist >= -1e-9, (case, i, u, dist)
                nearest_passed = min(nearest_passed, dist)
    assert n_passed >= 5 and n_failed >= 5, (n_passed, n_failed)
    assert nearest_passed < 0.05  # the passed paths come near things: the test has teeth


@pytest.fixture(scope="module")
def against() -> World:
    """A world holding cube3 by a real grasp where it stands, cube6 set against its +X face
    (touching: the pads close on its Y faces)."""
    w = World()
    cube = w.observe().cubes["cube3"]
    w.move_cube("cube6", cube.pos[:2] + np.r_[0.04, 0.0], cube.yaw)
    obs = w.observe()
    pick = w.ik(arch_path(obs.tip, cube.pos, 0.07), cube.yaw)
    assert w.execute(pick.qs, 1.5, pick_target="cube3").status is Status.SUCCESS
    assert w.grasp().cube == "cube3"
    return w


def _tcp_line(w: World, *offsets: np.ndarray) -> np.ndarray:
    """Joints along straight TCP lines from where it is through the given offsets [m]."""
    pts = [w.tip_position()]
    for off in offsets:
        pts.append(pts[-1] + off)
    line = np.vstack([np.linspace(a, b, 20) for a, b in itertools.pairwise(pts)])
    ik = w.ik(line, w.tip_yaw())
    assert ik.status is Status.SUCCESS
    return ik.qs


def test_a_held_cube_slides_up_along_the_cube_it_stood_against(against: World) -> None:
    """Lifting straight up along a touching neighbour passes, and by MuJoCo's exact distances it
    never goes more than 2 SLIDE into it, nor near anything else; random short moves from there
    pass only while they keep that (some are rejected: the test can fail)."""
    w = against
    ctx = w.check_context()
    m = w.checker.model
    proxy, cube6 = m.geom("held_proxy").id, m.geom("cube6").id
    d0 = w.checker.posed(w.q, ctx)
    assert mujoco.mj_geomDistance(m, d0, proxy, cube6, 1.0, None) < 1e-4  # they touch
    rng = np.random.default_rng(20)
    paths = [_tcp_line(w, np.r_[0.0, 0.0, 0.06])]
    while len(paths) < 16:
        off = np.r_[rng.uniform(-0.006, 0.006, 2), rng.uniform(0.0, 0.05)]
        paths.append(_tcp_line(w, off))
    d = mujoco.MjData(m)
    rules = _must_keep(w, ctx, paths[0][0])
    passed = []
    for qs in paths:
        res = w.validate(qs)
        if res.status is not Status.SUCCESS:
            assert res.bodies == ("held:cube3", "cube6"), res.message
            continue
        passed.append(qs)
        for i in range(len(qs) - 1):
            for u in np.linspace(0.0, 1.0, 8, endpoint=i == len(qs) - 2):
                q = qs[i] + u * (qs[i + 1] - qs[i])
                dist = _reference_nearest(w, ctx, q, d, rules, frozenset({cube6}))
                assert dist >= -1e-9, (i, u, dist)
    assert passed and passed[0] is paths[0]  # the straight lift passes
    assert 0 < len(passed) < len(paths)


def test_sliding_is_allowed_only_up_along_the_neighbour_in_the_lift_square(
    against: World,
) -> None:
    """Pushing the held cube into the neighbour fails, and so does sliding along its face out of
    the lift square (lifted off the table first); without a lift square the touching start
    fails as before."""
    w = against
    half = w.cell_square_side / 2 + 0.005
    into = w.validate(_tcp_line(w, np.r_[0.005, 0.0, 0.0]))
    assert into.status is Status.COLLISION and into.bodies == ("held:cube3", "cube6")
    up = np.r_[0.0, 0.0, 0.01]
    along = _tcp_line(w, up, np.r_[0.0, half + 0.005, 0.0])
    assert w.validate(_tcp_line(w, up)).status is Status.SUCCESS
    res = w.validate(along)
    assert res.status is Status.COLLISION and res.bodies == ("held:cube3", "cube6")
    assert res.i_step is not None and res.i_step > 20  # after the lift, leaving the square
    ctx = replace(w.check_context(), lift_xy=None, lift_at_start=False)
    res = w.checker.validate(_tcp_line(w, np.r_[0.0, 0.0, 0.06]), ctx)
    assert res.status is Status.COLLISION and res.i_step == 0


@pytest.fixture(scope="module")
def beside() -> World:
    """A world holding cube3 by a real grasp where it stands, cube6 turned 45° beside its +X
    face so that a finger geom, not the held cube, is within the margin of it."""
    w = World()
    cube = w.observe().cubes["cube3"]
    w.move_cube("cube6", cube.pos[:2] + np.r_[0.042, 0.035], cube.yaw + math.pi / 4)
    obs = w.observe()
    pick = w.ik(arch_path(obs.tip, cube.pos, 0.07), cube.yaw)
    assert w.execute(pick.qs, 1.5, pick_target="cube3").status is Status.SUCCESS
    assert w.grasp().cube == "cube3"
    return w


def _gripper_distance(w: World, ctx: CheckContext, q: np.ndarray, d: mujoco.MjData) -> float:
    """The smallest exact distance of the gripper's checked geoms (not the held cube) to cube6
    at ``q`` [m]."""
    checker = w.checker
    m = checker.model
    _posed(w, ctx, q, d)
    ids, flange = checker.active_geoms(True)
    proxy, cube6 = m.geom("held_proxy").id, m.geom("cube6").id
    return min(
        mujoco.mj_geomDistance(m, d, int(g), cube6, 1.0, None)
        for g in ids[flange].tolist()
        if g != proxy
    )


def test_the_gripper_slides_up_along_a_cube_it_stood_within_the_margin_of(beside: World) -> None:
    """Lifting straight up with a finger within the margin of a neighbour passes and never takes
    the gripper more than SLIDE into it (as the held cube); pushed into the neighbour or without
    a lift square, it fails as before."""
    w = beside
    ctx = w.check_context()
    d = mujoco.MjData(w.checker.model)
    q0 = w.q.copy()
    start = _gripper_distance(w, ctx, q0, d)
    margin = w.settings.sweep_margin
    assert 0.0 < start < margin  # within the margin, not touching
    m = w.checker.model
    held = mujoco.mj_geomDistance(m, w.checker.posed(q0, ctx), m.geom("held_proxy").id,
                                  m.geom("cube6").id, 1.0, None)  # fmt: skip
    assert held > margin  # the held cube is not: only the gripper's rule applies
    assert w.checker.slides_along(ctx) == ("cube6",)
    lift = _tcp_line(w, np.r_[0.0, 0.0, 0.06])
    assert w.validate(lift).status is Status.SUCCESS
    for i in range(len(lift) - 1):
        for u in np.linspace(0.0, 1.0, 8, endpoint=i == len(lift) - 2):
            q = lift[i] + u * (lift[i + 1] - lift[i])
            assert _gripper_distance(w, ctx, q, d) >= -SLIDE - 1e-9, (i, u)
    towards = w.validate(_tcp_line(w, np.r_[0.008, 0.008, 0.0]))
    assert towards.status is Status.COLLISION and towards.bodies is not None
    assert towards.bodies[1] == "cube6"
    plain = replace(ctx, lift_xy=None, lift_at_start=False)
    res = w.checker.validate(lift, plain)
    assert res.status is Status.COLLISION and res.i_step == 0


def _robot_points(world: World, q: np.ndarray, local: dict[int, np.ndarray]) -> np.ndarray:
    """World positions of points fixed in the checked robot geoms (``local``: geom -> points in
    its frame), the arm at ``q``."""
    ctx = world.check_context(held="cube2", lift_at_start=False)
    d = mujoco.MjData(world.checker.model)
    _posed(world, ctx, q, d)
    out = [d.geom_xpos[g] + pts @ d.geom_xmat[g].reshape(3, 3).T for g, pts in local.items()]
    return np.vstack(out)


def test_whole_robot_sweep_bound_covers_every_robot_point_inside_each_step(world: World) -> None:
    """No point of the checked geoms (held cube included) travels further along a joint-space
    step than the whole-robot bound, measured over 100 sub-steps."""
    rng = np.random.default_rng(4)
    m = world.checker.model
    ids, _ = world.checker.active_geoms(True)
    world.check_context(held="cube2", lift_at_start=False)  # the proxy sized as cube2
    local = {g: _surface_points(m, g, rng, 16) for g in ids.tolist()}
    u = np.linspace(0.0, 1.0, 101)
    tightness = []
    for i in range(30):
        q0 = _rand_configs(world, rng, 1)[0] if i % 2 else rng.uniform(-3.0, 3.0, 6)
        step = rng.uniform(-0.3, 0.3, 6)
        pts = np.stack([_robot_points(world, q, local) for q in q0 + u[:, None] * step])
        travel = np.linalg.norm(np.diff(pts, axis=0), axis=-1).sum(axis=0).max()
        qs = np.stack([q0, q0 + step])
        bound = path_sweep_bounds(qs, world.arm.flange2tcp, world.checker.link_extents)[0][0]
        assert travel <= bound + 1e-12, (i, travel, bound)
        tightness.append(travel / bound)
    assert max(tightness) > 0.3  # not vacuous


def test_levers_taken_inside_the_step_close_the_former_gap() -> None:
    """The lever arms' points themselves (the DH frame origins and the TCP, no extent): their
    travel along a step never exceeds the rigorous bound, while the former bound (each lever at
    the step's two waypoints only) falls short on some long steps; the worst shortfall it had
    is measured here (docs/sim.md quotes it)."""
    rng = np.random.default_rng(6)
    flange2tcp = np.eye(4)
    flange2tcp[:3, 3] = [0.0, 0.0, 0.1558]
    u = np.linspace(0.0, 1.0, 201)
    n_short, worst = 0, 0.0
    for _ in range(1500):
        # steps of two or three joints up to the IK's largest step (0.5 rad)
        q0 = rng.uniform(-np.pi, np.pi, 6)
        step = np.zeros(6)
        moved = rng.choice(6, int(rng.integers(2, 4)), replace=False)
        step[moved] = rng.uniform(-0.5, 0.5, len(moved))
        F = ur5e_frames(q0 + u[:, None] * step)
        tcp = (F[:, 6] @ flange2tcp)[:, :3, 3]
        anchors = np.concatenate([F[:, 1:, :3, 3], tcp[:, None]], axis=1)
        travel = np.linalg.norm(np.diff(anchors, axis=0), axis=-1).sum(axis=0).max()
        qs = np.stack([q0, q0 + step])
        assert travel <= path_sweep_bounds(qs, flange2tcp, 0.0)[0][0] + 1e-12
        old = _endpoint_lever_bound(qs, flange2tcp, 0.0)
        if travel > old:
            n_short += 1
            worst = max(worst, travel - old)
    assert n_short > 0 and worst > 1e-5, (n_short, worst)


def _endpoint_lever_bound(qs: np.ndarray, flange2tcp: np.ndarray, extent: float) -> float:
    """Σ_j |Δq_j| max(r_j(0), r_j(1)), the levers from the DH frames at the two waypoints."""
    F = ur5e_frames(qs)
    tcp = (F[:, 6] @ flange2tcp)[:, :3, 3]
    pts = np.concatenate([F[:, 1:, :3, 3], tcp[:, None]], axis=1)
    r = np.zeros((len(qs), 6))
    for j in range(6):
        v = pts[:, j:] - F[:, j, None, :3, 3]
        z = F[:, j, None, :3, 2]
        r[:, j] = np.linalg.norm(v - (v * z).sum(-1, keepdims=True) * z, axis=-1).max(1) + extent
    return float((np.abs(qs[1] - qs[0]) * np.maximum(r[0], r[1])).sum())


def test_every_robot_point_lies_within_its_joints_lever_arms(world: World) -> None:
    """The premise of the whole-robot bound, at waypoints: for every joint, every point of the
    links it moves (the largest held cube included) lies no further from its axis than the
    lever the bound takes (the links' extents measured on the checker model). A single 9 cm
    extent, as the bound used before, leaves the upper arm's and forearm's capsules out: they
    sit up to 0.21 m from the DH chain (its lateral offsets)."""
    from dmptamp.sim.sweep import N_GEO, joint_trig, waypoint_levers

    big = World(SceneConfig.from_cells(2, 2, {"cube1": (0, 0)}, cube_size=0.048, cube_height=0.15))
    rng = np.random.default_rng(5)
    worst_single = -np.inf
    for w, held in ((world, "cube2"), (big, "cube1")):
        checker = w.checker
        m = checker.model
        ctx = w.check_context(held=held, lift_at_start=False)
        checker.robot_poses(w.q, ctx)  # the context applied: the proxy sized as the cube
        ids, _ = checker.active_geoms(True)
        link = dict(zip(ids.tolist(), checker._tpl_i[1, 1, : len(ids)].tolist(), strict=True))
        local = {g: _surface_points(m, g, rng, 48) for g in ids.tolist()}
        d = mujoco.MjData(m)
        t = w.arm.flange2tcp[:3, 3].copy()
        geo, single = np.empty((1, N_GEO)), np.empty((1, N_GEO))
        qs = [*_rand_configs(w, rng, 40), *rng.uniform(-np.pi, np.pi, (120, 6))]
        for q in qs:
            _posed(w, ctx, q, d)
            F = w.arm.base2world @ ur5e_frames(q[None])[0]
            waypoint_levers(joint_trig(q[None]), 0, t, checker.link_extents, geo, 0)
            waypoint_levers(joint_trig(q[None]), 0, t, np.full(5, SWEEP_EXTENT), single, 0)
            for g, pts in local.items():
                world_pts = d.geom_xpos[g] + pts @ d.geom_xmat[g].reshape(3, 3).T
                for j in range(link[g]):  # joints 1 .. link move the geom
                    v = world_pts - F[j, :3, 3]
                    z = F[j, :3, 2]
                    dist = np.linalg.norm(v - np.outer(v @ z, z), axis=1).max()
                    assert dist <= geo[0, j] + 1e-12, (m.geom(g).name, j + 1, dist, geo[0, j])
                    worst_single = max(worst_single, dist - single[0, j])
    assert worst_single > 0.005  # the single extent falls short by millimetres to centimetres
