"""Joint tracking and contact watching during execution, as pure functions on arrays.

The world steps MuJoCo; these decide what the servos are told (:func:`tracking_reference`) and
which contacts end a movement (:func:`unexpected_contact`) or make a grasp (:func:`pad_contacts`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


def tracking_reference(
    qs: np.ndarray, times: np.ndarray, control_dt: float, kd_over_kp: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The joint references at every control update and the servo targets that track them.

    The waypoints are linearly interpolated at the control rate; position servos with damping
    lag a moving reference, so each gets ``q_ref + (kd/kp) q̇_ref`` (the velocity from finite
    differences of the references, zero at the end).

    Args:
        qs: Waypoints, shape (n, 6) [rad].
        times: Their time stamps from 0, increasing, shape (n,) [s].
        control_dt: Period of the control updates [s].
        kd_over_kp: Per joint servo damping over stiffness, shape (6,) [s].

    Returns:
        ``(refs, ctrls)``, each of shape (k, 6) [rad], one row per control update after t = 0.
    """
    duration = float(times[-1])
    n_ctrl = max(2, round(duration / control_dt))
    t_ctrl = np.linspace(0.0, duration, n_ctrl + 1)[1:]
    ref = np.stack([np.interp(t_ctrl, times, qs[:, j]) for j in range(qs.shape[1])], axis=1)
    vel = np.gradient(ref, t_ctrl, axis=0)
    vel[-1] = 0.0
    return ref, ref + vel * kd_over_kp


@dataclass(frozen=True)
class ContactRoles:
    """Which geoms are whose, for classifying contacts.

    Attributes:
        robot: Per geom, whether it is a collidable robot geom, shape (n_geom,).
        cube_index: Per geom, the index of the cube it belongs to or -1, shape (n_geom,).
        table: The table's geom id.
        pads_left: The left finger pads' geom ids.
        pads_right: The right finger pads' geom ids.
        cube_of_geom: Geom id -> the name of the cube it is.
    """

    robot: np.ndarray
    cube_index: np.ndarray
    table: int
    pads_left: frozenset[int]
    pads_right: frozenset[int]
    cube_of_geom: Mapping[int, str]


def unexpected_contact(
    geoms: np.ndarray,
    roles: ContactRoles,
    held: int,
    target: int,
    released: int,
    against: tuple[int, ...] = (),
) -> tuple[int, int] | None:
    """The first contact of the robot with the table or a cube (not the held one, the pick
    target, the cube just released or one of ``against``), or of the held cube with another cube
    (not one of ``against``).

    Args:
        geoms: The contacts' geom pairs, shape (n, 2).
        roles: Whose geoms are whose.
        held: Index of the held cube, or a negative number for none (as ``target`` and
            ``released``: the cube being grasped, the cube the open gripper still surrounds).
        against: Indices of the cubes the held cube and the robot may touch now (they stood
            against them and slide up along them in the held cube's lift square).

    Returns:
        ``(robot or held-cube geom, the other geom)``, or None.
    """
    g = geoms
    robot = roles.robot[g]
    cube = roles.cube_index[g]  # -1 for non-cubes
    one_robot = robot[:, 0] != robot[:, 1]
    other = np.where(robot[:, 0], g[:, 1], g[:, 0])
    other_cube = roles.cube_index[other]
    hit_robot = one_robot & (
        (other == roles.table)
        | (
            (other_cube >= 0)
            & (other_cube != held)
            & (other_cube != target)
            & (other_cube != released)
        )
    )
    both_cubes = (cube[:, 0] >= 0) & (cube[:, 1] >= 0)
    hit_held = both_cubes & ((cube[:, 0] == held) | (cube[:, 1] == held))
    if against:
        hit_held &= ~(np.isin(cube[:, 0], against) | np.isin(cube[:, 1], against))
        hit_robot &= ~np.isin(other_cube, against)
    bad = hit_robot | hit_held
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    if hit_robot[i]:
        r = int(g[i, 0] if robot[i, 0] else g[i, 1])
        return r, int(other[i])
    first = int(g[i, 0] if cube[i, 0] == held else g[i, 1])
    return first, int(g[i, 1] if first == g[i, 0] else g[i, 0])


def pad_contacts(geoms: np.ndarray, roles: ContactRoles) -> tuple[set[str], set[str]]:
    """The cubes touching the left and the right finger pads."""
    cube_of = roles.cube_of_geom
    left: set[str] = set()
    right: set[str] = set()
    for g1, g2 in geoms:
        g1, g2 = int(g1), int(g2)
        for a, b in ((g1, g2), (g2, g1)):
            cube = cube_of.get(b)
            if cube is None:
                continue
            if a in roles.pads_left:
                left.add(cube)
            elif a in roles.pads_right:
                right.add(cube)
    return left, right
