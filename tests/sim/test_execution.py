"""Execution, grasp detection, slips, snapshots, the attach mode and rendering (real MuJoCo)."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from dmptamp.sim import SceneConfig, SimSettings, Status, World
from dmptamp.sim.execution import ContactRoles, unexpected_contact
from dmptamp.sim.motions import arch_path, transfer


@pytest.fixture
def world() -> World:
    return World()


def _pick(world: World, cube: str) -> None:
    obs = world.observe()
    res = world.ik(arch_path(obs.tip, obs.cubes[cube].pos, 0.07), obs.cubes[cube].yaw)
    assert res.status is Status.SUCCESS
    assert world.execute(res.qs, 1.5, pick_target=cube).status is Status.SUCCESS


def test_grasp_detects_the_cube_between_the_pads(world: World) -> None:
    _pick(world, "cube5")
    res = world.grasp()
    assert res.status is Status.SUCCESS and res.cube == "cube5"
    assert world.observe().held == "cube5"
    up = world.tip_position() + np.array([0.0, 0.0, 0.08])
    lift = world.ik(np.linspace(world.tip_position(), up, 50), world.tip_yaw())
    assert world.execute(lift.qs, 1.0).status is Status.SUCCESS
    obs = world.observe()
    assert obs.occupancy[(1, 1)] is None  # lifted off its cell
    np.testing.assert_allclose(obs.cubes["cube5"].pos, world.tip_position(), atol=4e-3)


def test_grasp_of_nothing_fails(world: World) -> None:
    xy = world.cell_centre((2, 2))  # the empty cell
    res = world.ik(arch_path(world.tip_position(), np.r_[xy, 0.02], 0.07), 0.0)
    assert world.execute(res.qs, 1.5).status is Status.SUCCESS
    g = world.grasp()
    assert g.status is Status.GRASP_FAILED and g.cube is None
    assert world.observe().held is None


def test_a_slipped_cube_is_detected(world: World) -> None:
    _pick(world, "cube5")
    assert world.grasp().status is Status.SUCCESS
    # knock the cube out of the fingers (as a slip would), then move
    adr = world._cube_qpos["cube5"]
    world.data.qpos[adr : adr + 3] += np.array([0.0, 0.0, -0.03])
    up = world.tip_position() + np.array([0.0, 0.0, 0.08])
    lift = world.ik(np.linspace(world.tip_position(), up, 50), world.tip_yaw())
    res = world.execute(lift.qs, 1.0)
    assert res.status is Status.DROPPED
    assert world.observe().held is None


def test_execution_rejects_a_trajectory_that_does_not_start_here(world: World) -> None:
    far = world.q + 0.3
    assert world.execute(np.stack([far, far]), 1.0).status is Status.START_MISMATCH
    assert world.execute(np.zeros((3, 5)), 1.0).status is Status.INVALID_INPUT


def test_execution_stops_at_a_collision(world: World) -> None:
    a = np.r_[world.cell_centre((0, 0)), 0.03]
    b = np.r_[world.cell_centre((2, 0)), 0.03]
    down = world.ik(arch_path(world.tip_position(), a, 0.07), np.linspace(0.0, np.pi / 2, 200))
    assert world.execute(down.qs, 1.5).status is Status.SUCCESS  # fingers along X, over cube1
    flat = world.ik(np.linspace(a, b, 100), np.pi / 2)
    assert world.validate(flat.qs).status is Status.COLLISION
    res = world.execute(flat.qs, 1.5)
    assert res.status is Status.COLLISION
    assert res.bodies is not None and res.bodies[1] in {"cube1", "cube4"}


def test_snapshot_restore_reproduces_a_movement(world: World) -> None:
    snap = world.snapshot()
    obs = world.observe()
    res = world.ik(arch_path(obs.tip, obs.cubes["cube2"].pos, 0.07), 0.0)
    world.execute(res.qs, 1.0, pick_target="cube2")
    first = world.data.qpos.copy()
    world.restore(snap)
    np.testing.assert_array_equal(world.q, obs.q)
    world.execute(res.qs, 1.0, pick_target="cube2")
    np.testing.assert_array_equal(world.data.qpos, first)


def test_attach_mode_transfers_a_cube() -> None:
    world = World(SceneConfig(), SimSettings(grasp_mode="attach"))
    assert transfer(world, "cube3", (2, 2)).status is Status.SUCCESS
    assert world.observe().occupancy[(2, 2)] == "cube3"


def test_partial_overlap_is_reported() -> None:
    cfg = SceneConfig.from_cells(3, 3, {"a": (0, 0)})
    cube = cfg.cubes[0]
    cfg = SceneConfig(
        cubes=(type(cube)(cube.name, cube.cell, offset=(0.02, 0.0)),)
    )  # 20 mm off the centre: inside the 0.10 m cell, outside its 0.05 m square
    obs = World(cfg).observe()
    assert obs.occupancy[(0, 0)] is None
    assert ("a", (0, 0)) in obs.partial


def test_mink_ik_reaches_the_same_tips() -> None:
    world = World(SceneConfig(), SimSettings(ik_solver="mink"))
    tips = arch_path(world.tip_position(), np.r_[world.cell_centre((1, 1)), 0.06], 0.02, n=15)
    res = world.ik(tips, 0.0)
    assert res.status is Status.SUCCESS
    ref = World().ik(tips, 0.0)
    assert np.abs(res.qs - ref.qs).max() < 1e-3  # same branch, same solution


def test_render_and_record(world: World, tmp_path: Path) -> None:
    png = world.render(tmp_path / "frame.png", width=64, height=48)
    world.close()  # renderers are made again on demand
    assert png.stat().st_size > 0
    with world.record(tmp_path / "clip.mp4", width=64, height=48, fps=10) as rec:
        world.grasp()
    assert len(rec.frames) >= 4
    assert (tmp_path / "clip.mp4").stat().st_size > 0


def _polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test of two convex quadrilaterals (corners in order), touching = apart."""
    for poly in (a, b):
        for k in range(4):
            e = poly[(k + 1) % 4] - poly[k]
            axis = np.array([-e[1], e[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def test_occupancy_and_partial_overlaps_match_a_reference() -> None:
    world = World()
    rng = np.random.default_rng(11)
    half = world.cell_square_side / 2
    m, d = world.model, world.data
    seen_inside = seen_partial = 0
    for trial in range(30):
        # shift and turn every cube at random on the table, then read the symbolic state
        for name in world.cube_names:
            adr = world._cube_qpos[name]
            d.qpos[adr : adr + 2] += rng.uniform(-0.03, 0.03, 2) * (trial % 3 > 0)
            yaw = rng.uniform(-np.pi, np.pi) * (trial % 3 > 0)
            d.qpos[adr + 3 : adr + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_kinematics(m, d)
        obs = world.observe()
        for cell in world.config.cells:
            c = world.cell_centre(cell)
            square = c + half * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
            inside = [n for n, p in obs.cubes.items() if (np.abs(p.corners - c) <= half).all()]
            assert obs.occupancy[cell] == (inside[-1] if inside else None)
            seen_inside += bool(inside)
            for n, p in obs.cubes.items():
                want = not (np.abs(p.corners - c) <= half).all() and _polygons_overlap(
                    p.corners, square
                )
                assert ((n, cell) in obs.partial) == want
                seen_partial += want
        # reset for the next draw
        world._reset_to_home()
    assert seen_inside > 0 and seen_partial > 0


def test_the_held_cube_may_touch_only_the_cubes_it_stood_against() -> None:
    """Held cube 0 (geom 1) against cubes 1 and 2 (geoms 2, 3): a contact with a cube in
    ``against`` ends nothing, any other still does."""
    roles = ContactRoles(
        robot=np.zeros(4, dtype=bool),
        cube_index=np.array([-1, 0, 1, 2]),
        table=0,
        pads_left=frozenset(),
        pads_right=frozenset(),
        cube_of_geom={1: "a", 2: "b", 3: "c"},
    )
    to_b, to_c = np.array([[1, 2]]), np.array([[3, 1]])
    assert unexpected_contact(to_b, roles, 0, -2, -2) == (1, 2)
    assert unexpected_contact(to_b, roles, 0, -2, -2, (1,)) is None
    assert unexpected_contact(to_b, roles, 0, -2, -2, (2,)) == (1, 2)
    assert unexpected_contact(to_c, roles, 0, -2, -2, (1,)) == (1, 3)
    assert unexpected_contact(np.array([[2, 3]]), roles, 0, -2, -2) is None  # not held


def test_a_cube_grasped_against_a_neighbour_lifts_along_it(world: World) -> None:
    """cube6 set against cube3: cube3 grasped where it stands lifts straight up along it (the
    checker passes the lift, the contact watch lets the contact it starts with end), and cube6
    stays where it stood."""
    cube = world.observe().cubes["cube3"]
    world.move_cube("cube6", cube.pos[:2] + np.r_[0.04, 0.0], cube.yaw)
    before = world.observe().cubes["cube6"].pos
    _pick(world, "cube3")
    assert world.grasp().cube == "cube3"
    up = world.tip_position() + np.array([0.0, 0.0, 0.06])
    lift = world.ik(np.linspace(world.tip_position(), up, 30), world.tip_yaw())
    assert world.validate(lift.qs).status is Status.SUCCESS
    res = world.execute(lift.qs, 1.0)
    assert res.status is Status.SUCCESS, res.message
    assert world.held == "cube3"
    np.testing.assert_allclose(world.observe().cubes["cube6"].pos, before, atol=2e-3)
