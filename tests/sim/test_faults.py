"""Injected faults do what they say, are logged, and change the world (not only the view)."""

from __future__ import annotations

import numpy as np
import pytest

from dmptamp.errors import ConfigError
from dmptamp.geometry import fold_yaw
from dmptamp.sim import SceneConfig, Status
from dmptamp.sim.faults import FaultConfig, FaultyWorld
from dmptamp.sim.motions import Motion, arch_path, check_motion, perform, pick_goal, place_goal


def _world(kinds: str, **rates: float) -> FaultyWorld:
    faults = FaultConfig.parse(kinds, **rates)
    return FaultyWorld(SceneConfig(), faults, np.random.default_rng(3))


def _pick(world: FaultyWorld, cube: str) -> None:
    pose = world.observe().cubes[cube]
    tips = arch_path(world.tip_position(), pick_goal(world, pose, cube), 0.07)
    ik = world.ik(tips, np.linspace(world.tip_yaw(), fold_yaw(pose.yaw), len(tips)))
    assert perform(world, ik.qs, Motion.pick(cube)).ok


def test_bad_fault_configs_name_what_is_valid() -> None:
    with pytest.raises(ConfigError, match="valid: push, slip, block, noise, knock"):
        FaultConfig.parse("push,quake")
    with pytest.raises(ConfigError, match="slip_rate"):
        FaultConfig(kinds=("slip",), slip_rate=1.5)


def test_a_push_after_a_grasp_moves_a_resting_cube_and_is_logged() -> None:
    world = _world("push", push_rate=1.0)
    before = world.true_observation().placement()
    _pick(world, "cube3")
    (event,) = world.events
    assert event.kind == "push" and event.cube != "cube3" and event.cube in before
    moved = np.linalg.norm(
        world.true_observation().cubes[event.cube].pos[:2] - world.cell_centre(before[event.cube])
    )
    assert 0.01 <= moved <= 0.081
    assert event.changes_state == (event.before != event.after)


def test_a_slip_drops_the_held_cube_during_the_place_and_execution_says_so() -> None:
    world = _world("slip", slip_rate=1.0)
    _pick(world, "cube3")
    goal = place_goal(world, (2, 2), 0.04)
    tips = arch_path(world.tip_position(), goal, 0.09)
    ik = world.ik(tips, np.full(len(tips), world.tip_yaw()))
    motion = Motion.place("cube3", (2, 2))
    assert check_motion(world, ik.qs, motion).status is Status.SUCCESS
    done = perform(world, ik.qs, motion)
    assert done.status is Status.DROPPED and world.held is None
    assert [e.kind for e in world.events] == ["slip"]


def test_a_block_fills_the_target_cell_as_the_place_is_checked() -> None:
    world = _world("block", block_rate=1.0)
    _pick(world, "cube3")
    world.check_context(held="cube3", place_cell=(2, 2))
    (event,) = world.events
    assert event.kind == "block" and event.after == (2, 2) and event.changes_state
    assert world.true_observation().occupancy[(2, 2)] == event.cube


def test_a_block_puts_no_cube_into_the_grippers_reach() -> None:
    """The cell the gripper has just picked from is free, but a cube put there would land in
    the gripper: no fault, as for a push."""
    world = _world("block", block_rate=1.0)
    cell = world.observe().placement()["cube3"]
    _pick(world, "cube3")
    world.check_context(held="cube3", place_cell=cell)
    assert world.events == []
    assert world.true_observation().occupancy.get(cell) in (None, "cube3")


def test_noise_changes_what_is_seen_not_the_world() -> None:
    world = _world("noise", noise_mm=2.0)
    true = world.true_observation()
    seen = [world.observe() for _ in range(20)]
    errors = np.array([o.cubes["cube1"].pos[:2] - true.cubes["cube1"].pos[:2] for o in seen])
    assert 0.0005 < errors.std() < 0.004  # about 2 mm
    assert world.true_observation().cubes["cube1"].pos.tolist() == true.cubes["cube1"].pos.tolist()
    assert [e.kind for e in world.events] == ["noise"]
