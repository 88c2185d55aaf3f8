"""The executive end to end in MuJoCo: plan, encode, policy, DMP, IK, validate, execute, check."""

from __future__ import annotations

import gc
import weakref
from typing import Any

import numpy as np
import pytest

from dmptamp.bench.experiments import (
    TaskSpec,
    Variation,
    make_tasks,
    make_world,
    run_specs,
    scene_config,
)
from dmptamp.geometry import fold_yaw
from dmptamp.sim.faults import FaultConfig
from dmptamp.symbolic import PickPlace, Task
from dmptamp.tamp import DmpTampSolver, SolveStatus
from dmptamp.tamp.config import EncoderConfig, ExecutiveConfig, TampConfig
from dmptamp.tamp.movements import min_jerk_line
from dmptamp.tamp.records import OFFLINE_STAGES, STAGES, MovementStatus
from dmptamp.tamp.shapes import fallback_shapes

FAST = TampConfig(executive=ExecutiveConfig(move_duration=1.0))


def test_min_jerk_line_and_fold_yaw() -> None:
    ys = min_jerk_line(np.zeros(3), np.array([0.0, 0.0, -0.1]), 50)
    assert ys.shape == (50, 3) and np.allclose(ys[-1], [0, 0, -0.1])
    assert np.all(np.diff(ys[:, 2]) <= 1e-15)
    for yaw in np.linspace(-4, 4, 33):
        g = fold_yaw(float(yaw))
        assert -np.pi / 4 - 1e-12 <= g < np.pi / 4
        k = (yaw - g) / (np.pi / 2)
        assert abs(k - round(k)) < 1e-9


def test_fallback_shapes_start_with_the_request_and_only_get_safer(policy: Any) -> None:
    lo, hi = policy.rc_range
    for rc, rl in [(0.1, 0.3), (0.35, 1.0), (0.95, 0.5)]:
        shapes = list(
            fallback_shapes(rc, rl, trained_rl=policy.trained_rl, rc_range=policy.rc_range)
        )
        assert shapes[0].inputs == (rc, rl)
        assert len({s.inputs for s in shapes}) == len(shapes)
        for s in shapes:
            assert lo <= s.rc <= hi and s.rc >= min(rc, hi) - 1e-12
            assert s.rl >= rl - 1e-12 and s.rl in policy.trained_rl
        rcs = [s.rc for s in shapes]
        assert rcs == sorted(rcs)


def test_three_standard_tasks_succeed_at_the_first_attempt(policy: Any) -> None:
    solver = DmpTampSolver(policy, config=FAST)
    experiment = run_specs("standard", make_tasks("standard", 3, seed=0), solver)
    s = experiment.summary
    assert s["tasks_succeeded"] == 3, [t.result.message for t in experiment.tasks]
    assert s["first_attempt_success"] == s["actions"] == s["succeeded"]
    assert s["actions"] == sum(len(t.result.plan) for t in experiment.tasks)
    assert s["pick"] + s["straight_moves"] >= s["actions"]
    assert s["place_free"] + s["place_obstacle"] == s["actions"]
    lo, hi = policy.rc_range
    for task in experiment.tasks:
        timing = task.result.timing
        assert timing.task_s > 0 and timing.online_s > timing.task_s
        # online compute per task: task planning and every action's online stages
        online = sum(a.online_s for a in task.result.actions)
        assert timing.task_s + online <= timing.online_s + 1e-9
        for action in task.result.actions:
            assert action.online_s == pytest.approx(
                sum(getattr(action.stages, k) for k in STAGES if k not in OFFLINE_STAGES)
            )
            assert action.stages.execute > 0 and action.stages.plan == 0.0
            for move in (action.pick, action.place):
                assert move is not None and move.status is MovementStatus.SUCCESS
                if move.inputs is not None:
                    rc, rl = move.inputs
                    assert lo - 1e-9 <= rc <= hi + 1e-9
                    assert rl in policy.trained_rl


def test_a_corridor_that_misses_the_obstacle_is_caught_by_validation(policy: Any) -> None:
    # A corridor too narrow to see anything: every place is encoded as free (r_c = 0.1) though
    # a row of cubes lies in the way. Validation must catch the low arch and pick a higher or
    # steeper shape before anything moves; the cube still ends in its cell.
    task = Task(
        3,
        3,
        start={"cube1": (0, 0), "cube2": (1, 0), "cube3": (1, 1)},
        goal={"cube1": (2, 0)},
        name="over-row",
    )
    blind = TampConfig(
        encoder=EncoderConfig(corridor_half_width=1e-6, free_rl="random"),
        executive=ExecutiveConfig(move_duration=1.0),
    )
    rng = np.random.default_rng(5)
    spec = TaskSpec(task, Variation(cube_height=0.08), (0, 0))
    from dmptamp.sim import World

    world = World(scene_config(spec))
    result = DmpTampSolver(policy, config=blind).solve(task, world, rng)
    assert result.status is SolveStatus.SUCCESS, result.message
    assert result.plan == (PickPlace("cube1", (0, 0), (2, 0)),)
    place = result.actions[0].place
    assert place is not None and place.kind == "place_free"
    assert place.shape_fallback, place.shapes_tried
    assert place.shapes_tried[0].status == "collision"
    assert place.shapes_tried[-1].status == "success"
    assert result.counters["shape_fallbacks"] >= 1
    assert world.observe().occupancy[(2, 0)] == "cube1"


def test_a_cube_knocked_into_another_cell_makes_the_executive_replan(policy: Any) -> None:
    # After the first place a bystander cube ends in another (empty) cell: the check sees a valid
    # symbolic state that differs from the plan's and the executive re-plans from it.
    import mujoco

    from dmptamp.sim import World

    task = Task(
        3,
        3,
        start={"cube1": (0, 0), "cube2": (0, 2), "cube3": (2, 2)},
        goal={"cube1": (1, 1), "cube3": (2, 0)},
        name="knocked",
    )
    spec = TaskSpec(task, Variation(), (0, 0))

    class KnockingWorld(World):
        releases = 0

        def release(self) -> Any:
            out = super().release()
            self.releases += 1
            if self.releases == 1:
                adr = self.model.jnt_qposadr[self.model.joint("cube2_free").id]
                xy = self.cell_centre((1, 2))
                self.data.qpos[adr : adr + 3] = [xy[0], xy[1], self.table_height + 0.02]
                self.data.qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
                self.data.qvel[:] = 0.0
                mujoco.mj_forward(self.model, self.data)
            return out

    world = KnockingWorld(scene_config(spec))
    result = DmpTampSolver(policy, config=FAST).solve(task, world, np.random.default_rng(0))
    assert result.status is SolveStatus.SUCCESS, result.message
    assert result.counters["replans"] == 1 and result.counters["planner_calls"] == 2
    first = result.actions[0]
    assert not first.ok and first.attempts[0].observed_matches_plan is False
    occupancy = world.observe().occupancy
    assert occupancy[(1, 1)] == "cube1" and occupancy[(2, 0)] == "cube3"
    assert occupancy[(1, 2)] == "cube2"


@pytest.mark.slow
@pytest.mark.parametrize("experiment", ["standard", "generalize", "mixed"])
def test_twenty_tasks_every_action_succeeds_at_the_first_attempt(
    policy: Any, experiment: str
) -> None:
    # default (time-optimal) timing; tall cubes: the next pick starts with the palm within the
    # margin of the cube just released, which validation and execution allow near its centre
    solver = DmpTampSolver(policy)
    run = run_specs(experiment, make_tasks(experiment, 20, seed=0), solver)
    s = run.summary
    assert s["tasks_succeeded"] == 20, [t.result.message for t in run.tasks if t.result.message]
    retried = [
        (t.name, a.action.cube, [m.message for m in a.attempts])
        for t in run.tasks
        for a in t.result.actions
        if not a.first_attempt_success
    ]
    assert s["first_attempt_success"] == s["actions"], retried
    if experiment == "standard":
        assert s["distinct_place_obstacle_inputs"] == 5  # thesis: 5
        assert 0.1 - 1e-9 <= s["rc_min"] and s["rc_max"] <= 0.31


def test_the_pick_after_placing_a_tall_cube_passes_its_released_cube_to_the_simulator(
    policy: Any,
) -> None:
    # Ĥ = 0.112 m (2.8 x 0.04, the generalisation maximum): after placing cube1 the palm sits
    # within the margin of its top; the next pick is valid only with cube1 named as released.
    from dmptamp.sim import World

    task = Task(
        3, 3, start={"cube1": (0, 0), "cube2": (0, 2)}, goal={"cube1": (2, 0), "cube2": (2, 2)}
    )
    spec = TaskSpec(task, Variation(cube_height=0.112), (0, 0))
    calls: list[tuple[str | None, str | None]] = []
    without: list[str] = []  # status of the same pick validated without the allowance

    class RecordingWorld(World):
        def ground(self, *args: Any, **kwargs: Any) -> Any:
            calls.append((kwargs.get("pick_target"), kwargs.get("released")))
            if kwargs.get("released") is not None:
                plain = {k: v for k, v in kwargs.items() if k != "released"}
                without.append(super().ground(*args, **plain).outcomes[0].status.value)
            return super().ground(*args, **kwargs)

    world = RecordingWorld(scene_config(spec))
    result = DmpTampSolver(policy, config=FAST).solve(task, world, np.random.default_rng(0))
    assert result.status is SolveStatus.SUCCESS, result.message
    assert all(a.first_attempt_success for a in result.actions)
    first = result.plan[0].cube
    second = result.plan[1].cube
    assert (second, first) in calls  # one call for the pick, the released cube named
    assert "collision" in without
    occupancy = world.observe().occupancy
    assert occupancy[(2, 0)] == "cube1" and occupancy[(2, 2)] == "cube2"


def test_a_world_that_differs_from_the_task_start_is_planned_from_what_is_observed(
    policy: Any,
) -> None:
    from dmptamp.sim import World

    task = Task(3, 3, start={"cube1": (0, 0), "cube2": (0, 1)}, goal={"cube1": (2, 2)})
    world = World.for_task(Task(3, 3, {"cube1": (1, 0), "cube2": (0, 1)}, {}))
    result = DmpTampSolver(policy, config=FAST).solve(task, world, np.random.default_rng(0))
    assert result.status is SolveStatus.SUCCESS, result.message
    assert len(result.notes) == 1
    note = result.notes[0]
    assert "(0, 0): task cube1, observed empty" in note
    assert "(1, 0): task empty, observed cube1" in note
    assert result.plan[0].from_cell == (1, 0)  # from where cube1 really is
    assert world.observe().placement()["cube1"] == (2, 2)


def test_a_world_that_cannot_hold_the_task_is_refused(policy: Any) -> None:
    from dmptamp.sim import World
    from dmptamp.tamp import WorldMismatchError

    task = Task(3, 3, start={"cube1": (0, 0), "cube9": (0, 1)}, goal={"cube1": (2, 2)})
    world = World.for_task(Task(3, 3, {"cube1": (0, 0), "cube2": (0, 1)}, {}))
    with pytest.raises(WorldMismatchError, match=r"missing \['cube9'\].*\['cube2'\]"):
        DmpTampSolver(policy).solve(task, world, np.random.default_rng(0))
    small = World.for_task(Task(2, 3, {"cube1": (0, 0), "cube9": (0, 1)}, {}))
    with pytest.raises(WorldMismatchError, match="grid is 2x3, the task's 3x3"):
        DmpTampSolver(policy).solve(task, small, np.random.default_rng(0))


def test_world_for_task_builds_the_start_state() -> None:
    from dmptamp.sim import World

    task = Task(2, 3, {"a1": (0, 0), "b2": (1, 2)}, {"a1": (1, 1)})
    world = World.for_task(task, cube_height=0.06, cube_heights={"b2": 0.09})
    assert world.observe().placement() == dict(task.start)
    assert {c.name: c.height for c in world.config.cubes} == {"a1": 0.06, "b2": 0.09}


@pytest.mark.parametrize(
    ("side", "height"),
    [(0.024, 0.032), (0.024, 0.112), (0.048, 0.032), (0.048, 0.112), (0.025, 0.036)],
)
def test_cubes_across_the_thesis_ranges_pick_and_place_at_the_first_attempt(
    policy: Any, side: float, height: float
) -> None:
    # the corners of design.md §9's ranges (L̂ 0.024-0.048 m, Ĥ 0.032-0.112 m) and the short,
    # narrow cube whose closed pads once reached the table (generalize seed 1, task 12)
    from dmptamp.sim import World

    task = Task(3, 3, {"a": (0, 0), "b": (0, 1), "c": (1, 1)}, {"a": (2, 2), "c": (0, 0)})
    world = World.for_task(task, cube_size=side, cube_height=height)
    result = DmpTampSolver(policy).solve(task, world, np.random.default_rng(0))
    assert result.status is SolveStatus.SUCCESS, result.message
    assert all(a.first_attempt_success for a in result.actions)


@pytest.mark.parametrize("faults", ["", "push,slip,block,noise,knock"])
def test_a_solved_world_is_freed_when_its_last_reference_goes(policy: Any, faults: str) -> None:
    """No reference cycle keeps a world (its two MuJoCo models, about 90 MB) alive after a
    solve: with the cyclic garbage collector off, it is freed as soon as it is deleted (a world
    in a cycle waits for a collection that its few Python objects rarely trigger, and a process
    solving task after task held a dozen dead worlds)."""
    spec, rng = make_tasks("standard", 1, seed=0)[0]
    fault_config = FaultConfig.parse(faults, seed=0) if faults else None
    solver = DmpTampSolver(policy, config=FAST)
    gc.collect()
    gc.disable()
    try:
        world = make_world(spec, fault_config)
        result = solver.solve(spec.task, world, rng)
        ref = weakref.ref(world)
        del world
        alive = ref() is not None
    finally:
        gc.enable()
    assert result.actions
    assert not alive
