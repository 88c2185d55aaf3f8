"""The world on the main path: observe, IK, validate, execute, grasp, release (real MuJoCo)."""

import numpy as np
import pytest

from dmptamp.sim import Status, World


def arch(a: np.ndarray, b: np.ndarray, height: float, n: int = 200) -> np.ndarray:
    """A minimum-jerk path from a to b lifted by a sine arch (a fixed analytic shape)."""
    s = np.linspace(0.0, 1.0, n)
    u = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = a + (b - a) * u[:, None]
    p[:, 2] += height * np.sqrt(np.sin(np.pi * u))
    return p


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def test_initial_observation_matches_the_config(world: World) -> None:
    obs = world.observe()
    assert obs.held is None
    expected = {c.cell: c.name for c in world.config.cubes}
    for cell, name in obs.occupancy.items():
        assert name == expected.get(cell)
    assert obs.partial == ()
    np.testing.assert_allclose(obs.tip, world.home_tip(), atol=2e-3)
    for name, pose in obs.cubes.items():
        np.testing.assert_allclose(pose.pos[2], world.table_height + 0.02, atol=1e-3)
        assert pose.corners.shape == (4, 2)
        assert name in world.cube_names


def test_ik_tracks_the_tip_path(world: World) -> None:
    goal = np.r_[world.cell_centre((0, 0)), world.table_height + 0.02]
    tips = arch(world.tip_position(), goal, 0.05)
    res = world.ik(tips, 0.0)
    assert res.status is Status.SUCCESS
    assert res.qs.shape == (200, 6)
    assert np.abs(np.diff(res.qs, axis=0)).max() < 0.1
    np.testing.assert_allclose(res.qs[0], world.q, atol=1e-3)


def test_ik_failure_names_the_waypoint(world: World) -> None:
    tips = np.array([[0.45, 0.0, 0.1], [0.45, 0.0, 0.1], [3.0, 0.0, 0.1]])
    res = world.ik(tips)
    assert res.status is Status.IK_FAILED
    assert res.i_failed == 2


def test_validation_finds_a_path_through_a_cube(world: World) -> None:
    a = np.r_[world.cell_centre((0, 0)), world.table_height + 0.02]
    b = np.r_[world.cell_centre((2, 0)), world.table_height + 0.02]
    res = world.ik(arch(world.tip_position(), a, 0.05), 0.0)
    pick = world.validate(res.qs, pick_target="cube1")
    assert pick.status is Status.SUCCESS
    # Along X with the fingers along Y, cube4 would pass between the open fingers; a held cube
    # cannot pass it.
    a[2] += 0.01  # a held cube 1 cm above the table
    b[2] += 0.01
    flat = world.ik(np.linspace(a, b, 100), 0.0, q_start=res.qs[-1])
    assert flat.status is Status.SUCCESS
    assert world.validate(flat.qs).status is Status.SUCCESS
    hit = world.validate(flat.qs, held="cube1")
    assert hit.status is Status.COLLISION
    assert hit.bodies == ("held:cube1", "cube4")
    assert hit.i_step is not None and 20 < hit.i_step < 60


def test_table_counts_as_an_obstacle(world: World) -> None:
    xy = world.cell_centre((2, 2))
    res = world.ik(np.array([[*xy, 0.05], [*xy, -0.01]]), 0.0)
    assert res.status is Status.SUCCESS
    assert not world.is_valid(res.qs[-1])
    assert world.is_valid(res.qs[0])
