"""A fixed analytic arch and a scripted pick-and-place, to show the world working without DMPs.

The TAMP executive gets its paths from the DMP shape policy; this module is for examples, tests and
benchmarks of the simulator alone. The arch lifts a minimum-jerk straight line by
``height * sin(π u)^(1/4)``, so that it leaves and reaches the table almost vertically.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.sim.world import Status, World

MIN_RISE = 0.06  # smallest arch rise: keeps the last centimetres of a descent near vertical [m]


def arch_path(start: np.ndarray, goal: np.ndarray, height: float, n: int = 200) -> np.ndarray:
    """An arch from ``start`` to ``goal``.

    Args:
        start: Start TCP position, shape (3,) [m].
        goal: Goal TCP position, shape (3,) [m].
        height: Rise of the apex above the start-goal line [m].
        n: Number of waypoints.

    Returns:
        Waypoints, shape (n, 3) [m], evenly spaced in time.
    """
    s = np.linspace(0.0, 1.0, n)
    u = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum-jerk timing
    a, b = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    path = a + (b - a) * u[:, None]
    path[:, 2] += height * np.sin(np.pi * u) ** 0.25
    return path


@dataclass(frozen=True)
class TransferResult:
    """Outcome of :func:`transfer`.

    Attributes:
        status: SUCCESS or the status of the first step that failed.
        stage: ``"pick"``, ``"grasp"``, ``"place"``, ``"release"`` or ``"done"``.
        message: Explanation.
    """

    status: Status
    stage: str
    message: str = ""


def transfer(
    world: World,
    cube: str,
    cell: tuple[int, int],
    *,
    clearance: float = 0.03,
    duration: float = 2.0,
) -> TransferResult:
    """Pick ``cube`` and place it in ``cell`` over everything in between, with two arches.

    Each movement is solved by IK, validated, then executed; the arch height clears the tallest
    cube by ``clearance``.

    Args:
        world: The world (gripper empty).
        cube: Cube to move.
        cell: Target cell.
        clearance: Clearance over the tallest cube [m].
        duration: Duration of each movement [s].
    """
    obs = world.observe()
    pose = obs.cubes[cube]
    tallest = max(c.height for c in obs.cubes.values())
    z0 = world.table_height
    # pick: from the current TCP down onto the cube's centre
    pick_h = max(MIN_RISE, z0 + tallest + clearance - max(obs.tip[2], pose.pos[2]))
    tips = arch_path(obs.tip, pose.pos, pick_h)
    # turn to the cube's faces on the way (a square's yaw is defined up to quarter turns)
    yaw_now = world.tip_yaw()
    ik = world.ik(tips, np.linspace(yaw_now, world.grasp_yaw(pose.yaw, yaw_now), len(tips)))
    if ik.status is not Status.SUCCESS:
        return TransferResult(ik.status, "pick", ik.message)
    val = world.validate(ik.qs, pick_target=cube)
    if val.status is not Status.SUCCESS:
        return TransferResult(val.status, "pick", val.message)
    ex = world.execute(ik.qs, duration, pick_target=cube)
    if ex.status is not Status.SUCCESS:
        return TransferResult(ex.status, "pick", ex.message)
    gr = world.grasp()
    if gr.status is not Status.SUCCESS or gr.cube != cube:
        return TransferResult(Status.GRASP_FAILED, "grasp", gr.message or f"grasped {gr.cube}")
    # place: the held cube's bottom clears the tallest cube
    goal = np.r_[world.cell_centre(cell), z0 + pose.height / 2]
    tip = world.tip_position()
    place_h = z0 + tallest + clearance + pose.height / 2 - max(tip[2], goal[2])
    tips = arch_path(tip, goal, max(MIN_RISE, place_h))
    # turn the cube back onto the grid's axes on the way
    ik = world.ik(tips, np.linspace(world.tip_yaw(), 0.0, len(tips)))
    if ik.status is not Status.SUCCESS:
        return TransferResult(ik.status, "place", ik.message)
    val = world.validate(ik.qs, place_cell=cell)
    if val.status is not Status.SUCCESS:
        return TransferResult(val.status, "place", val.message)
    ex = world.execute(ik.qs, duration)
    if ex.status is not Status.SUCCESS:
        return TransferResult(ex.status, "place", ex.message)
    rel = world.release()
    if rel.status is not Status.SUCCESS:
        return TransferResult(rel.status, "release", rel.message)
    return TransferResult(Status.SUCCESS, "done")
