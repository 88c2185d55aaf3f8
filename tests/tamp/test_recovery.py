"""The executive's recovery decisions, on records alone (no simulator)."""

from __future__ import annotations

import math

from dmptamp.symbolic.task import PickPlace
from dmptamp.tamp.records import AttemptRecord, MovementRecord, MovementStatus, ShapeTried
from dmptamp.tamp.recovery import (
    PLACE_RAISE,
    Next,
    blocking_cube,
    clear_cell,
    decide,
    reroute_cell,
    rescues,
)
from dmptamp.timing import PathMetrics

ACTION = PickPlace("a", (0, 0), (1, 1))
CELLS = tuple((r, c) for r in range(3) for c in range(3))
RAN = PathMetrics(1.0, 0.3, 0.1, 0.02, 5.0)


def _move(kind: str, status: MovementStatus, ran: bool = True, **kw: object) -> MovementRecord:
    return MovementRecord(kind, status, quality=RAN if ran else None, **kw)  # type: ignore[arg-type]


def _decide(attempt: AttemptRecord, observed: dict | None, **kw: object) -> object:
    args = {"held": None, "attempts_left": 3, "yaw_offset": 0.0} | kw
    return decide(attempt, ACTION, observed, {"a": (1, 1), "b": (0, 1)}, **args)  # type: ignore[arg-type]


def test_a_matching_check_is_done_and_moved_cubes_mean_a_replan() -> None:
    ok = AttemptRecord(
        1, _move("pick", MovementStatus.SUCCESS), _move("place_free", MovementStatus.SUCCESS), True
    )
    assert _decide(ok, {"a": (1, 1), "b": (0, 1)}).next is Next.DONE
    pushed = AttemptRecord(1, ok.pick, ok.place, False)
    assert _decide(pushed, {"a": (1, 1), "b": (2, 2)}).next is Next.REPLAN
    off = _decide(pushed, {"a": (1, 1)})
    assert off.next is Next.RESCUE and "b" in off.reason


def test_nothing_ran_tries_the_other_faces_then_gives_up_never_the_same_again() -> None:
    failed = AttemptRecord(1, _move("pick", MovementStatus.NO_VALID_SHAPE, ran=False))
    first = _decide(failed, None)
    assert first.next is Next.RETRY and first.yaw_offset == math.pi / 2
    second = _decide(failed, None, yaw_offset=math.pi / 2)
    assert second.next is Next.ABORT and "cannot be done here" in second.reason


def test_a_neighbour_in_the_grippers_way_is_cleared() -> None:
    blocked = _move(
        "pick",
        MovementStatus.GOAL_INFEASIBLE,
        ran=False,
        goal_collision=("ur5e/gripper/left_pad", "b"),
    )
    decision = _decide(
        AttemptRecord(1, blocked), {"a": (0, 0), "b": (0, 1)}, yaw_offset=math.pi / 2
    )
    assert decision.next is Next.CLEAR and decision.blocker == "b"
    action = clear_cell({"a": (0, 0), "b": (0, 1)}, CELLS, "b", (0, 0))
    assert action == PickPlace("b", (0, 1), (2, 2))  # the free cell furthest away


def test_a_pick_that_could_not_run_clears_a_neighbour_seen_before_it() -> None:
    """A pick that stopped before anything ran leaves no observation after it; the placement
    seen before it says whether the cube in the way stands on a cell (it can be moved)."""
    blocked = _move(
        "pick",
        MovementStatus.GOAL_INFEASIBLE,
        ran=False,
        goal_collision=("ur5e/gripper/right_follower", "b"),
    )
    attempt = AttemptRecord(1, blocked)
    assert _decide(attempt, None, yaw_offset=math.pi / 2).next is Next.ABORT
    seen = _decide(attempt, None, yaw_offset=math.pi / 2, before={"b": (0, 1)})
    assert seen.next is Next.CLEAR and seen.blocker == "b"
    off_cell = _decide(attempt, None, yaw_offset=math.pi / 2, before={"a": (0, 0)})
    assert off_cell.next is Next.ABORT  # b stands on no cell: not a pickplace to make


def test_a_neighbour_every_place_shape_starts_against_is_cleared() -> None:
    """Every shape hit the same cube at waypoint 0 with the held cube or the gripper: set the
    cube down and move the neighbour away; an arm link or the table is no such case."""
    for robot in ("held:a", "ur5e/gripper/left_spring_link"):
        tried = tuple(ShapeTried((0.1 * k, 1.0), "collision", 0, (robot, "b")) for k in range(1, 4))
        stuck = _move("place_free", MovementStatus.NO_VALID_SHAPE, ran=False, shapes_tried=tried)
        decision = _decide(AttemptRecord(1, None, stuck), None, held="a")
        assert decision.next is Next.CLEAR and decision.blocker == "b" and decision.set_down
    for robot, other in (("ur5e/forearm_link", "b"), ("held:a", "table")):
        tried = (ShapeTried((0.1, 1.0), "collision", 0, (robot, other)),)
        stuck = _move("place_free", MovementStatus.NO_VALID_SHAPE, ran=False, shapes_tried=tried)
        assert _decide(AttemptRecord(1, None, stuck), None, held="a").next is not Next.CLEAR


def test_a_place_whose_pads_reach_the_table_lets_go_higher_once() -> None:
    low = _move(
        "place_free",
        MovementStatus.GOAL_INFEASIBLE,
        ran=False,
        goal_collision=("ur5e/gripper/right_pad", "table"),
    )
    attempt = AttemptRecord(1, None, low)
    first = _decide(attempt, None, held="a")
    assert first.next is Next.RETRY and first.place_raise == PLACE_RAISE
    assert _decide(attempt, None, held="a", place_raise=PLACE_RAISE).place_raise == PLACE_RAISE
    assert (
        _decide(attempt, None, held="a", place_raise=PLACE_RAISE, yaw_offset=math.pi / 2).next
        is Next.ABORT
    )


def test_a_place_that_would_turn_the_wrist_past_its_limit_turns_the_other_way_once() -> None:
    """Every place shape failed its IK at waypoint 0 (the arm's own configuration: a joint
    would pass its limit): retry with the cube turned half a turn the other way, once."""
    tried = tuple(ShapeTried((0.1 * k, 1.0), "ik_failed", 0) for k in range(1, 4))
    turned = _move("place_free", MovementStatus.NO_VALID_SHAPE, ran=False, shapes_tried=tried)
    attempt = AttemptRecord(2, _move("pick", MovementStatus.SUCCESS), turned)
    first = _decide(attempt, None, held="a", yaw_offset=math.pi / 2)
    assert first.next is Next.RETRY and first.yaw_offset == -math.pi / 2
    again = _decide(AttemptRecord(3, None, turned), None, held="a", yaw_offset=-math.pi / 2)
    assert again.next is Next.ABORT
    later = tuple(ShapeTried((0.1, 1.0), "ik_failed", 40) for _ in range(2))
    other = _move("place_free", MovementStatus.NO_VALID_SHAPE, ran=False, shapes_tried=later)
    retry = _decide(AttemptRecord(2, _move("pick", MovementStatus.SUCCESS), other), None, held="a")
    assert retry.next is Next.RETRY and retry.yaw_offset == 0.0  # not this case


def test_a_taken_target_names_the_blocker_and_a_free_cell_is_found() -> None:
    assert blocking_cube(MovementStatus.GOAL_INFEASIBLE, ("held:a", "b"), ("a", "b")) == "b"
    assert blocking_cube(MovementStatus.GOAL_INFEASIBLE, ("held:a", "table"), ("a", "b")) is None
    assert blocking_cube(MovementStatus.COLLISION, ("held:a", "b"), ("a", "b")) is None
    occupied = {"b": (1, 1), "c": (0, 0)}
    assert reroute_cell(occupied, CELLS, ((0, 0),), (1, 1)) in {(0, 1), (1, 0), (1, 2), (2, 1)}
    assert reroute_cell(occupied, CELLS, ((2, 2),), (1, 1)) == (2, 2)
    full = {f"c{i}": c for i, c in enumerate(CELLS)}
    assert reroute_cell(full, CELLS, (), (1, 1)) is None


def test_rescues_put_cubes_back_into_their_cell_or_the_nearest_free_one() -> None:
    actions = rescues(
        ["a", "b"], {"a": (0, 0), "b": (2, 2)}, {"c": (2, 2)}, CELLS, {"a": (0, 1), "b": (2, 1)}
    )
    assert actions[0] == PickPlace("a", (0, 1), (0, 0))
    assert actions[1].cube == "b" and actions[1].to_cell in {(2, 1), (1, 1), (2, 0), (1, 2)}
    assert len({a.to_cell for a in actions}) == 2


def test_an_attempt_that_ran_and_failed_is_retried_until_attempts_run_out() -> None:
    dropped = AttemptRecord(
        1, _move("pick", MovementStatus.SUCCESS), _move("place_free", MovementStatus.DROPPED)
    )
    assert _decide(dropped, {"b": (0, 1)}).next is Next.RETRY
    assert _decide(dropped, {"b": (0, 1)}, attempts_left=0).next is Next.ABORT
