"""What the executive does after an attempt fails: pure decisions on records and observations.

An attempt at ``pickplace(from, to, cube)`` can end in ways that call for different answers:

=============================  =============================================================
what happened                  what changes the outcome
=============================  =============================================================
the action reached its state   nothing: the next action
other cubes left their cells   re-plan from the observed state (every cube on a cell), or
(pushed, knocked)              first put back the cubes that stand on no cell (a *rescue*)
the cube fell (a slip) or a    another attempt, from where the cube is now
movement stopped at a contact
the place's target cell is     set the cube down in another free cell (*re-route*), then
taken by another cube          re-plan
nothing ran (no valid shape,   another grasp: the gripper's yaw a quarter turn on (the cube is
the goal itself collides or    square); a place whose pads would reach the table first lets go
is out of reach)               of the cube a centimetre up; when both fail: a neighbour that
                               stands where the open gripper must go is moved away (*clear*)
                               and the task re-planned; else the action cannot be done here —
                               never the same shapes again
=============================  =============================================================
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from dmptamp.sim.scene import GRIPPER_PREFIX
from dmptamp.symbolic.task import Cell, PickPlace
from dmptamp.tamp.records import AttemptRecord, MovementRecord, MovementStatus

#: Quarter turns tried for the gripper's goal yaw when nothing could run, in order.
YAW_OFFSETS = (0.0, math.pi / 2)
#: How high above the table a place may let go of its cube when the pads would reach the table
#: first (a cube seated high in the gripper) [m]: it drops that far, well inside a cell.
PLACE_RAISE = 0.01


class Next(enum.Enum):
    """The executive's next step after an attempt."""

    DONE = "done"  # the action reached its expected state
    RETRY = "retry"  # another attempt at the same action (``yaw_offset`` says with which grasp)
    REPLAN = "replan"  # plan again from the observed state
    RESCUE = "rescue"  # put cubes that stand on no cell back on one, then re-plan
    CLEAR = "clear"  # move the cube that stands in the gripper's way elsewhere, then re-plan
    ABORT = "abort"  # nothing left that can change the outcome


@dataclass(frozen=True)
class Decision:
    """What to do next, and why."""

    next: Next
    reason: str = ""
    yaw_offset: float = 0.0
    blocker: str | None = None  # CLEAR: the cube to move away
    place_raise: float = 0.0  # RETRY: set the cube down from this high above the table [m]
    set_down: bool = False  # CLEAR: open the gripper where it is first (the held cube rests)


def _changed(
    observed: Mapping[str, Cell], expected: Mapping[str, Cell], cube: str
) -> tuple[set[str], set[str]]:
    """The other cubes that are not where expected: (in another cell, on no cell)."""
    moved, off = set(), set()
    for k, cell in expected.items():
        if k == cube:
            continue
        seen = observed.get(k)
        if seen is None:
            off.add(k)
        elif seen != cell:
            moved.add(k)
    return moved, off


def decide(
    attempt: AttemptRecord,
    action: PickPlace,
    observed: Mapping[str, Cell] | None,
    expected: Mapping[str, Cell],
    *,
    held: str | None,
    attempts_left: int,
    yaw_offset: float,
    place_raise: float = 0.0,
    before: Mapping[str, Cell] | None = None,
) -> Decision:
    """The next step after ``attempt`` (module docstring).

    Args:
        attempt: The attempt just made.
        action: Its action.
        observed: The placement observed after it (cube -> cell, cubes on no cell left out), or
            None if nothing was observed (the attempt stopped before its place).
        expected: The placement the plan expects after the action.
        held: The cube in the gripper now.
        attempts_left: Attempts the action may still make.
        yaw_offset: The goal-yaw offset this attempt used.
        place_raise: How high above the table this attempt set the cube down [m].
        before: The placement observed before the attempt (what a pick that could not run
            found around its cube), or None.
    """
    if observed is not None and attempt.observed_matches_plan and held is None:
        place = attempt.place
        if place is not None and place.ok:
            return Decision(Next.DONE)
    if held is not None and held != action.cube:
        return Decision(Next.ABORT, f"holding {held}, expected {action.cube} or nothing")
    if observed is not None and held is None:
        moved, off = _changed(observed, expected, action.cube)
        if attempt.rerouted is not None and action.cube not in observed:
            off.add(action.cube)  # set down in another cell, but not squarely on it
        if off:
            return Decision(Next.RESCUE, f"{sorted(off)} stand on no cell")
        if moved or attempt.rerouted is not None:
            what = f"{sorted(moved)} are in other cells" if moved else "the target was taken"
            return Decision(Next.REPLAN, what)
    movements = attempt.movements
    nothing_ran = bool(movements) and not any(m.executed for m in movements)
    last = movements[-1] if movements else None
    if (
        nothing_ran
        and last is not None
        and last.kind != "pick"
        and last.goal_collision is not None
        and last.goal_collision[1] == "table"
        and place_raise < PLACE_RAISE
        and attempts_left > 0
    ):
        # the cube sits high in the gripper (a re-grasp after a drop): the pads would reach
        # the table before the cube does; set it down from a little higher instead
        why = f"{last.kind}: {last.goal_collision[0]} would reach the table; from higher"
        return Decision(Next.RETRY, why, yaw_offset, place_raise=PLACE_RAISE)
    if (
        last is not None
        and last.kind != "pick"
        and not last.executed
        and held == action.cube
        and _turns_past_a_limit(last)
        and yaw_offset in YAW_OFFSETS
        and attempts_left > 0
    ):
        # the place would turn a joint (the wrist) past its limit from where the arm is: turn
        # the cube half a turn the other way (a cube looks the same; the wrist turns back)
        why = f"{last.kind}: a joint would pass its limit; turning the other way"
        return Decision(Next.RETRY, why, yaw_offset - math.pi, place_raise=place_raise)
    stuck_to = _lift_contact(last) if nothing_ran and last is not None else None
    if stuck_to is not None and held == action.cube:
        # the held cube (or the gripper) touches a neighbour where it stands: no lift can
        # leave without touching it; set the cube back down and move the neighbour away
        why = f"{action.cube} touches {stuck_to} where it stands; moving {stuck_to} away"
        return Decision(Next.CLEAR, why, blocker=stuck_to, set_down=True)
    if nothing_ran:
        i = YAW_OFFSETS.index(yaw_offset) if yaw_offset in YAW_OFFSETS else len(YAW_OFFSETS)
        last = movements[-1]
        if i + 1 < len(YAW_OFFSETS) and attempts_left > 0:
            why = f"{last.kind}: {last.status.value}; trying the other pair of faces"
            return Decision(Next.RETRY, why, YAW_OFFSETS[i + 1], place_raise=place_raise)
        detail = last.message or last.status.value
        if last.goal_collision is not None:
            robot, other = last.goal_collision
            around = observed if observed is not None else before
            if (
                last.kind == "pick"
                and around is not None
                and other in around
                and other != action.cube
                and not robot.startswith("held:")
            ):
                # the open gripper cannot get around the cube: its neighbour is in the way
                why = f"pick: {robot} would hit {other} at the grasp; moving {other} away"
                return Decision(Next.CLEAR, why, blocker=other)
            detail += f" (the goal itself: {robot} against {other})"
        return Decision(Next.ABORT, f"{last.kind} cannot be done here: {detail}")
    if attempts_left <= 0:
        return Decision(Next.ABORT, "no attempts left")
    return Decision(Next.RETRY, _failure(attempt), yaw_offset)


def _turns_past_a_limit(move: MovementRecord) -> bool:
    """Whether every shape of a movement failed its IK at the first waypoint: the arm's own
    configuration, so no branch from it stays inside the joint limits (docs/sim.md)."""
    tried = move.shapes_tried
    return bool(tried) and all(s.status == "ik_failed" and s.step == 0 for s in tried)


def _lift_contact(move: MovementRecord) -> str | None:
    """The cube every shape of a place hit with the held cube or the gripper at its very first
    waypoint, if one did, else None: the held cube stands against it further than the checker
    lets it slide up along a neighbour (docs/sim.md), or the gripper is within the margin of
    it where it stands (a cube set there under it)."""
    if move.kind == "pick" or not move.shapes_tried:
        return None
    hits = {s.bodies for s in move.shapes_tried if s.step == 0 and s.bodies is not None}
    if len(hits) != 1 or len(hits) != len({s.bodies for s in move.shapes_tried}):
        return None
    robot, other = next(iter(hits))
    near = robot.startswith("held:") or robot.startswith(GRIPPER_PREFIX)
    return other if near and other != "table" else None


def _failure(attempt: AttemptRecord) -> str:
    for m in attempt.movements:
        if not m.ok:
            return f"{m.kind}: {m.status.value} {m.message}".strip()
    return attempt.message or "the observed state differs from the plan's"


def blocking_cube(
    status: MovementStatus, goal_collision: tuple[str, str] | None, cubes: Sequence[str]
) -> str | None:
    """The cube that stands in a place's goal (a taken target cell), if that is why it failed."""
    if status is not MovementStatus.GOAL_INFEASIBLE or goal_collision is None:
        return None
    other = goal_collision[1]
    return other if other in cubes else None


def _nearest_free(full: set[Cell], cells: Sequence[Cell], here: Cell) -> Cell | None:
    """The free cell nearest ``here`` (grid steps; row-major order breaks ties), or None."""
    free = [c for c in cells if c not in full]
    if not free:
        return None
    return min(free, key=lambda c: (abs(c[0] - here[0]) + abs(c[1] - here[1]), c))


def reroute_cell(
    occupied: Mapping[str, Cell],
    cells: Sequence[Cell],
    prefer: Sequence[Cell],
    taken: Cell,
    covered: Iterable[Cell] = (),
) -> Cell | None:
    """A free cell to set a cube down in instead of ``taken``: the first free one of ``prefer``,
    else the free cell nearest ``taken``; None if none is free. ``covered``: cells a cube lies
    across without occupying them (not free either)."""
    full = set(occupied.values()) | {taken} | set(covered)
    for cell in prefer:
        if cell not in full:
            return cell
    return _nearest_free(full, cells, taken)


def rescues(
    off: Sequence[str],
    expected: Mapping[str, Cell],
    occupied: Mapping[str, Cell],
    cells: Sequence[Cell],
    near: Mapping[str, Cell],
    covered: Iterable[Cell] = (),
) -> tuple[PickPlace, ...]:
    """Actions that put cubes standing on no cell back on one: each into its expected cell if
    that is free, else into the free cell nearest where it lies (``near``: the cell nearest each
    cube, the action's ``from_cell``). ``covered``: cells a cube lies across (not free)."""
    full = set(occupied.values()) | set(covered)
    out = []
    for cube in off:
        want = expected.get(cube)
        target = want if want is not None and want not in full else None
        if target is None:
            target = _nearest_free(full, cells, near[cube])
        if target is None:
            break
        full.add(target)
        out.append(PickPlace(cube, near[cube], target))
    return tuple(out)


def clear_cell(
    occupied: Mapping[str, Cell],
    cells: Sequence[Cell],
    blocker: str,
    stuck: Cell,
    covered: Iterable[Cell] = (),
) -> PickPlace | None:
    """The action that moves ``blocker`` out of the way of a cube near ``stuck``: into the free
    cell furthest from ``stuck`` (grid steps; row-major order breaks ties), None if none is free.
    ``covered``: cells a cube lies across (not free)."""
    full = set(occupied.values()) | set(covered)
    free = [c for c in cells if c not in full]
    if not free or blocker not in occupied:
        return None
    far = max(free, key=lambda c: (abs(c[0] - stuck[0]) + abs(c[1] - stuck[1]), (-c[0], -c[1])))
    return PickPlace(blocker, occupied[blocker], far)
