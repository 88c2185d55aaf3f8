"""The compiled movement path against its plain parts: top-down IK, the streaming pass, the
grounding loop, the observation (real MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

from dmptamp.sim import SceneConfig, Status, World, sweep, topdown
from dmptamp.sim import kinematics as kin
from dmptamp.sim.ik import flange_targets
from dmptamp.sim.motions import Motion, arch_path, ground_motion
from dmptamp.sim.observe import observe
from dmptamp.sim.results import Grounding


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def _tips(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    a = np.r_[rng.uniform(0.25, 0.7), rng.uniform(-0.3, 0.3), rng.uniform(0.0, 0.4)]
    b = np.r_[rng.uniform(0.25, 0.7), rng.uniform(-0.3, 0.3), rng.uniform(0.0, 0.4)]
    return arch_path(a, b, rng.uniform(0.02, 0.2), 60), np.r_[rng.uniform(-2, 2, 2)]


def test_top_down_closed_form_equals_the_general_one(world: World) -> None:
    """Same branch rule, same joints (to 1e-9) and the same failing waypoint, on arches all over
    the workspace from starts near and far from the path's branch."""
    arm = world.arm
    lo, hi = world.joint_limits[:, 0].copy(), world.joint_limits[:, 1].copy()
    t, base = arm.flange2tcp[:3, 3].copy(), arm.base2world[:3, 3].copy()
    rng = np.random.default_rng(0)
    ext = world.checker.link_extents
    n_fail = 0
    for trial in range(200):
        tips, (y0, y1) = _tips(rng)
        yaws = np.linspace(y0, y1, len(tips))
        q0 = world.home_q + rng.normal(0, [0.02, 0.3, 1.0][trial % 3], 6)
        T06 = arm.world2base @ flange_targets(tips, yaws, arm.flange2tcp)
        ref, i_ref, _ = kin.ur5e_ik_path(T06, q0, world.joint_limits, 0.5)
        qs, trig, i_failed = topdown.topdown_ik_path(tips, yaws, t, base, q0, lo, hi, 0.5)
        steps_qs, steps, i_steps = topdown.topdown_path_steps(
            tips, y0, y1, t, base, q0, lo, hi, 0.5, ext
        )
        if ref is None:
            n_fail += 1
            assert i_failed == i_ref == i_steps
            continue
        np.testing.assert_allclose(qs, ref, atol=1e-9)
        np.testing.assert_allclose(steps_qs, ref, atol=1e-9)
        np.testing.assert_allclose(trig, sweep.joint_trig(qs), atol=1e-9)
        # the streaming pass's bounds are the sweep bounds of its path
        whole, flange = sweep.sweep_from_trig(qs, trig, t, ext, 0.1, 0.2)
        np.testing.assert_allclose(steps[:, 0], whole, atol=1e-9)
        rigid = steps[:, 1] + 0.1 * steps[:, 2] + 0.2 * steps[:, 3]
        np.testing.assert_allclose(rigid, flange, atol=1e-9)
    assert 0 < n_fail < 200


def test_dh_frames_compiled_equal_the_numpy_ones() -> None:
    rng = np.random.default_rng(1)
    base = np.r_[np.eye(3).ravel(), 0.1, -0.2, 0.3]
    out = np.empty((7, 12))
    for q in rng.uniform(-3.0, 3.0, (50, 6)):
        kin.dh_frames(q, base, out)
        F = kin.ur5e_frames(q[None])[0]
        F[:, :3, 3] += base[9:]
        np.testing.assert_allclose(out[:, :9].reshape(7, 3, 3), F[:, :3, :3], atol=1e-12)
        np.testing.assert_allclose(out[:, 9:], F[:, :3, 3], atol=1e-12)


def _grounding_both_ways(world: World, motion: Motion, paths: np.ndarray, yaws: tuple) -> tuple:
    start, goal = paths[0, 0], paths[0, -1]
    fused = ground_motion(world, motion, start, goal, yaws, paths=paths)
    world._fused = False
    try:
        steps = ground_motion(world, motion, start, goal, yaws, paths=paths)
    finally:
        world._fused = True
    return fused, steps


def test_one_compiled_call_grounds_as_ik_then_validate_do(world: World) -> None:
    """Candidate paths tried in order (a collision, an unreachable one, then valid ones) give the
    same outcomes, the same first valid path and the same checks whether the loop is one
    compiled call or World.ik and World.validate shape by shape."""
    obs = world.observe()
    cube = obs.cubes["cube1"]
    n = 120
    c5 = obs.cubes["cube5"].pos
    # sideways through cube5 at its height, the fingers open across the way: a pad hits it
    through = np.linspace(c5 + np.r_[0.0, -0.07, 0.01], c5 + np.r_[0.0, 0.07, 0.01], n)
    unreachable = np.linspace(obs.tip, np.r_[1.5, 0.0, 0.2], n)
    arch = arch_path(obs.tip, cube.pos, 0.07, n)
    paths = np.stack([through, unreachable, arch, arch])  # the last one is never tried
    motion = Motion.pick("cube1")
    yaws = (world.tip_yaw(), float(cube.yaw))
    fused, steps = _grounding_both_ways(world, motion, paths, yaws)
    assert [o.status for o in fused.outcomes] == [o.status for o in steps.outcomes]
    assert [o.status for o in fused.outcomes] == [
        Status.COLLISION,
        Status.IK_FAILED,
        Status.SUCCESS,
    ]
    assert [(o.step, o.bodies) for o in fused.outcomes] == [
        (o.step, o.bodies) for o in steps.outcomes
    ]
    assert fused.chosen == steps.chosen == 2
    assert fused.qs is not None and steps.qs is not None
    np.testing.assert_allclose(fused.qs, steps.qs, atol=1e-12)
    assert fused.n_checked == steps.n_checked


def test_a_place_grounds_with_the_held_cube_as_validate_checks_it() -> None:
    w = World()
    obs = w.observe()
    cube = obs.cubes["cube3"]
    pick = ground_motion(
        w, Motion.pick("cube3"), obs.tip, cube.pos, (w.tip_yaw(), float(cube.yaw)),
        paths=arch_path(obs.tip, cube.pos, 0.07)[None],
    )  # fmt: skip
    assert pick.qs is not None
    assert w.execute(pick.qs, 1.5, pick_target="cube3").status is Status.SUCCESS
    assert w.grasp().cube == "cube3"
    goal = np.r_[w.cell_centre((2, 2)), w.table_height + cube.height / 2]
    good = arch_path(w.tip_position(), goal, 0.12)
    # 1 cm above the table all the way: cube3 runs into cube6 on (1, 2)
    lift = np.r_[0.0, 0.0, 0.01]
    low = np.linspace(w.tip_position() + lift, goal + lift, 200)
    for cell, want in (((2, 2), Status.SUCCESS), ((0, 0), Status.COLLISION)):
        fused, steps = _grounding_both_ways(
            w, Motion.place("cube3", cell), np.stack([good]), (w.tip_yaw(), 0.0)
        )
        assert fused.outcomes[0].status is want is steps.outcomes[0].status
        assert fused.outcomes[0].bodies == steps.outcomes[0].bodies
    fused, steps = _grounding_both_ways(
        w, Motion.place("cube3", (2, 2)), np.stack([low, good]), (w.tip_yaw(), 0.0)
    )
    assert [o.status for o in fused.outcomes] == [Status.COLLISION, Status.SUCCESS]
    assert fused.outcomes[0].bodies == steps.outcomes[0].bodies
    assert fused.outcomes[0].bodies is not None and fused.outcomes[0].bodies[0] == "held:cube3"


def test_straight_lines_need_no_model_and_unknown_names_are_refused(world: World) -> None:
    obs = world.observe()
    cube = obs.cubes["cube5"]
    above = cube.pos + np.r_[0.0, 0.0, 0.1]
    g = world.ground(above, cube.pos, (0.0, 0.0), shapes=[(np.nan, np.nan)], pick_target="cube5")
    assert g.outcomes and g.outcomes[0].status in (
        Status.SUCCESS,
        Status.COLLISION,
        Status.IK_FAILED,
    )
    from dmptamp.errors import SimError

    with pytest.raises(SimError, match="unknown cube"):
        world.ground(above, cube.pos, (0.0, 0.0), shapes=[(np.nan, np.nan)], pick_target="nope")
    with pytest.raises(SimError, match="unknown cell"):
        world.ground(above, cube.pos, (0.0, 0.0), shapes=[(np.nan, np.nan)], place_cell=(9, 9))
    with pytest.raises(SimError, match="need a model"):
        world.ground(above, cube.pos, (0.0, 0.0), shapes=[(0.2, 0.5)])


@pytest.mark.parametrize("seed", [0, 1])
def test_one_compiled_observation_equals_the_array_rule(seed: int) -> None:
    """World.observe (one compiled call on the physics state) and observe() on the same poses
    give the same cubes, occupancy, partial overlaps, tip and joints; a cube pushed half out of
    its cell shows as a partial overlap in both."""
    rng = np.random.default_rng(seed)
    w = World(SceneConfig())
    w.move_cube("cube2", w.cell_centre((0, 1)) + rng.uniform(-0.05, 0.05, 2), rng.uniform(-1, 1))
    got = w.observe()
    d = w.data
    bodies = [w.model.body(n).id for n in w.cube_names]
    xmat = d.xmat[bodies]
    want = observe(
        w.cube_names, np.array(d.xpos[bodies]), np.arctan2(xmat[:, 3], xmat[:, 0]),
        np.array(d.xquat[bodies]), np.array([c.size for c in w.config.cubes]),
        np.array([c.height for c in w.config.cubes]), held=w.held, cells=w.config.cells,
        centres=np.array([w.cell_centre(c) for c in w.config.cells]),
        square_side=w.cell_square_side, table_height=w.table_height, tip=w.tip_position(), q=w.q,
    )  # fmt: skip
    assert dict(got.occupancy) == dict(want.occupancy)
    assert got.placement() == want.placement()
    assert got.partial == want.partial
    np.testing.assert_allclose(got.tip, want.tip)
    np.testing.assert_allclose(got.q, want.q)
    for name in w.cube_names:
        a, b = got.cubes[name], want.cubes[name]
        np.testing.assert_allclose(a.pos, b.pos)
        np.testing.assert_allclose(a.corners, b.corners, atol=1e-15)
        np.testing.assert_allclose(a.quat, b.quat)
        assert a.yaw == pytest.approx(b.yaw, abs=1e-15) and a.height == b.height
    assert got.arrays is not None
    np.testing.assert_allclose(
        got.arrays.corners, np.stack([want.cubes[n].corners for n in w.cube_names])
    )


def test_a_path_that_needs_a_joint_turned_a_whole_turn_first_is_refused(world: World) -> None:
    """The IK shifts a branch by a whole turn of a joint to fit its limits; a movement from the
    current joints cannot start there (the arm would have to turn that joint first), so the
    grounding reports it as an IK failure at waypoint 0 instead of a path execution refuses.
    The wrist at 6.2 rad (limit 2π): turning the yaw one way needs more than the limit, the
    other way does not (the test can fail both ways)."""
    q = world.q.copy()
    tip = world.tip_position()
    up = tip + np.r_[0.0, 0.0, 0.05]

    def line(yaws: tuple[float, float]) -> Grounding:
        return world.ground(tip, up, yaws, shapes=[(np.nan, np.nan)], q_start=q, check=False)

    turned = 6.2 - q[5]  # the TCP is on joint 6's axis: turning it only turns the yaw
    q[5] = 6.2
    yaw = next(  # the yaw of the tip with the wrist at 6.2 (its sign relative to q6)
        world.tip_yaw() + sign * turned
        for sign in (1.0, -1.0)
        if (g := line((world.tip_yaw() + sign * turned,) * 2)).qs is not None
        and np.abs(g.qs[0] - q).max() < 1e-6
    )
    outcomes = {turn: line((yaw, yaw + turn)) for turn in (0.6, -0.6)}
    refused = [g for g in outcomes.values() if g.qs is None]
    kept = [g for g in outcomes.values() if g.qs is not None]
    assert len(refused) == 1 and len(kept) == 1
    assert refused[0].outcomes[0].status is Status.IK_FAILED and refused[0].outcomes[0].step == 0
    assert kept[0].qs is not None and np.abs(kept[0].qs[0] - q).max() < 1e-6
