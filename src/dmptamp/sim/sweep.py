"""Sweep bounds: how far any point of the UR5e, its gripper or a held cube moves per path step.

The swept collision check (:mod:`dmptamp.sim.validation`) advances along a joint path by these
bounds (conservative advancement): per step a bound for the whole robot, joint by joint with
each joint's lever arm over the links it moves, and a tighter one for the bodies rigid with the
flange from the rigid-body velocity (:func:`path_sweep_bounds` gives the derivations). Both are
computed in closed form from the joints' trigonometry with the UR5e's DH parameters of
:mod:`dmptamp.sim.kinematics`; the top-down IK (:mod:`dmptamp.sim.topdown`) hands over its own
trigonometry (:func:`sweep_from_trig`) or runs the per-waypoint parts (:func:`waypoint_levers`,
:func:`step_bounds`) in its own pass.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dmptamp.sim.kinematics import UR5E_A, UR5E_D


def sweep_bounds(qs: np.ndarray, flange2tcp: np.ndarray, extent: float | np.ndarray) -> np.ndarray:
    """Upper bounds on how far any point of the arm, gripper or held cube moves per step.

    Joint j moves a point by at most ``|Δq_j| R_j``, with ``R_j`` a bound on the largest
    distance from its axis of the links it moves, anywhere inside the step. At a waypoint
    (``r_j``, :func:`waypoint_levers`): link k is rigid with the segment from DH origin k - 1 to
    origin k (link 6: origin 5 to 6 and on to the TCP) and lies within ``extent`` of it;
    distance to a line is convex, so the link lies no further from the axis than the segment's
    farther end plus its extent. Inside the step that distance changes only through the joints
    beyond j (turning about axis j keeps it; the joints before j move the point and the axis
    alike), at a rate of at most S_j = Σ_{k>j} |Δq_k| R_k, so
    ``R_j = max(r_j(0), r_j(1)) + S_j / 2``, from joint 6 (S_6 = 0) down to joint 1. Taking
    the levers at the two waypoints alone (``max(r_j(0), r_j(1))``) could fall short inside a
    long step.

    The distances are invariant under joint 1's rotation, so the frame origins and the TCP are
    computed in closed form in frame 1's axes (u along x1, w along y1 = world z, t along z1; the
    axes of joints 2 to 4 are parallel to z1), with the same DH parameters as
    :func:`~dmptamp.sim.kinematics.ur5e_frames` (``tests/sim/test_kinematics.py`` compares the
    two).

    Args:
        qs: Joint trajectory, shape (n, 6) [rad].
        flange2tcp: The TCP in the flange frame, shape (4, 4).
        extent: How far the points of links 2..6 lie from their segments [m]: one value for
            all, or one per link, shape (5,) (:attr:`dmptamp.sim.Checker.link_extents`
            measures them on the checker model).

    Returns:
        Bounds, shape (n - 1,) [m].
    """
    return path_sweep_bounds(qs, flange2tcp, extent, None)[0]


def path_sweep_bounds(
    qs: np.ndarray,
    flange2tcp: np.ndarray,
    extent: float | np.ndarray,
    flange_body: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-step motion bounds for the whole robot and for the bodies rigid with the flange.

    The first array is :func:`sweep_bounds`. The second (with ``flange_body``) bounds the speed
    of every point rigidly attached to the flange (the last wrist link, the gripper with its
    fingers held still, a held cube) along the joint-space segment between two waypoints, from
    the rigid-body velocity v_tcp + ω × r (r: the point minus the TCP, ‖r‖ <= e, and at most ρ
    from the flange axis z5 through the TCP):

    * ω = Δq1 z0 + (Δq2 + Δq3 + Δq4) z1 + Δq5 z4 + Δq6 z5 (the axes of joints 2 to 4 are
      parallel), so ‖ω × r‖ <= |ω·z5| ρ + ‖ω_⊥‖ e. At a waypoint ω·z5 = Δq1 (z0·z5) +
      (Δq2 + Δq3 + Δq4)(z1·z5) + Δq6 (z4 ⟂ z5) and ‖ω_⊥‖ <= |Δq1| sin∠(z0, z5) +
      |Δq2 + Δq3 + Δq4| sin∠(z1, z5) + |Δq5|. Inside the segment the axes turn by at most
      L = Σ|Δq_j| per unit of the segment, so each term is the larger of its values at the two
      ends plus L² (half a segment at rate <= 2 L²). For a top-down gripper ω_⊥ vanishes at the
      waypoints and ω·z5 is the yaw rate: the part far above the TCP then costs only ρ.
    * ‖v_tcp(u)‖ <= ‖t(1) − t(0)‖ + ½ sup‖t''‖. With ∂t/∂q_k = z_k × (t − o_k), the Jacobi
      identity gives ∂²t/∂q_j∂q_k = z_j × (z_k × (t − o_k)) for j <= k, so its norm is at most
      r_max(j,k), the TCP's distance from that axis: sup‖t''‖ <= Σ_jk |Δq_j Δq_k| r_max(j,k), each
      r taken at the nearer end plus the step's whole-robot bound (neither the TCP nor the axis
      moves further).

    The TCP positions t are exact at the waypoints (forward kinematics). Near the goal of a
    pick or a place, where the gripper is the part close to the table and the cubes, the bound
    is several times tighter than the joint-by-joint one.

    Args:
        qs: Joint trajectory, shape (n, 6) [rad].
        flange2tcp: The TCP in the flange frame, shape (4, 4).
        extent: As :func:`sweep_bounds`.
        flange_body: ``(ρ, e)`` of the flange-rigid points [m], or None.

    Returns:
        ``(whole, flange)``, each of shape (n - 1,) [m]; ``flange`` is None without
        ``flange_body``.
    """
    q = np.ascontiguousarray(qs, dtype=float)
    t = np.ascontiguousarray(flange2tcp[:3, 3], dtype=float)
    radius, reach_r = flange_body if flange_body is not None else (0.0, 0.0)
    ext = np.ascontiguousarray(np.broadcast_to(np.asarray(extent, dtype=float), (N_LINKS,)))
    whole, flange = _sweep_kernel(q, t, ext, float(radius), float(reach_r))
    return whole, (flange if flange_body is not None else None)


#: The links whose extents the whole-robot bound takes (2 .. 6: the shoulder turns in place).
N_LINKS = 5

#: Columns of the per-waypoint trigonometry the sweep bounds read (as the top-down IK gives it):
#: cos and sin of θ1, θ2, θ5, θ6, θ2 + θ3 and θ2 + θ3 + θ4.
N_TRIG = 12


@numba.njit(cache=True, error_model="numpy")
def joint_trig(q: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The trigonometry :func:`sweep_from_trig` reads, from joint angles (n, 6) -> (n, 12)."""
    n = q.shape[0]
    out = np.empty((n, N_TRIG))
    for i in range(n):
        th23 = q[i, 1] + q[i, 2]
        th234 = th23 + q[i, 3]
        for c, th in enumerate((q[i, 0], q[i, 1], q[i, 4], q[i, 5], th23, th234)):
            out[i, 2 * c] = math.cos(th)
            out[i, 2 * c + 1] = math.sin(th)
    return out


@numba.njit(cache=True)
def _sweep_kernel(
    q: np.ndarray, t: np.ndarray, extent: np.ndarray, radius: float, reach_r: float
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled (tests call it through numba)
    """:func:`path_sweep_bounds` as loops (numba)."""
    return sweep_from_trig(q, joint_trig(q), t, extent, radius, reach_r)


@numba.njit(cache=True, error_model="numpy")
def sweep_from_trig(
    q: np.ndarray,
    trig: np.ndarray,
    t: np.ndarray,
    extent: np.ndarray,
    radius: float,
    reach_r: float,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled (tests call it through numba)
    """:func:`path_sweep_bounds` from the joint angles and their trigonometry
    (:func:`joint_trig`, or the top-down IK's own): per waypoint the frame origins and the TCP
    in frame 1's axes (:func:`waypoint_levers`), then per step the two bounds
    (:func:`step_bounds`)."""
    n = q.shape[0]
    geo = np.empty((n, N_GEO))
    for i in range(n):
        waypoint_levers(trig, i, t, extent, geo, i)
    whole = np.empty(n - 1)
    flange = np.empty(n - 1)
    parts = np.empty(4)
    for i in range(n - 1):
        step_bounds(q, i, i + 1, geo, i, i + 1, parts)
        whole[i] = parts[0]
        flange[i] = parts[1] + parts[2] * radius + parts[3] * reach_r
    return whole, flange


#: Per-waypoint quantities of the sweep bounds (:func:`waypoint_levers`): the levers r_j
#: (6), the TCP's distance from each axis (6), the TCP in the base frame less d1 (3), z0·z5,
#: z1·z5.
N_GEO = 17


@numba.njit(cache=True, error_model="numpy", inline="always")
def waypoint_levers(
    trig: np.ndarray, i: int, t: np.ndarray, ext: np.ndarray, out: np.ndarray, row: int
) -> None:  # pragma: no cover - compiled
    """Waypoint ``i``'s lever arms, TCP and axis cosines (:data:`N_GEO` values into
    ``out[row]``) from its trigonometry (``trig[i]``, :func:`joint_trig`'s columns).

    Link k (2..6) is rigid with the segment from DH origin k - 1 (on joint k's axis) to origin k
    (link 6: origin 5 to 6 and on to the TCP), and every point of it lies within ``ext[k - 2]``
    of that segment. Distance to a line is convex, so the points of link k lie no further from
    joint j's axis than the segment's farther end plus ``ext[k - 2]``; the lever r_j is the
    largest of these over the links joint j moves (k >= j)."""
    a2, a3 = UR5E_A[1], UR5E_A[2]
    d4, d5, d6 = UR5E_D[3], UR5E_D[4], UR5E_D[5]
    tx, ty, tz = t[0], t[1], t[2]
    e2, e3, e4, e5, e6 = ext[0], ext[1], ext[2], ext[3], ext[4]
    c1, s1 = trig[i, 0], trig[i, 1]
    c2, s2 = trig[i, 2], trig[i, 3]
    c5, s5 = trig[i, 4], trig[i, 5]
    c6, s6 = trig[i, 6], trig[i, 7]
    c23, s23 = trig[i, 8], trig[i, 9]
    c234, s234 = trig[i, 10], trig[i, 11]
    # In frame 1's axes (u along x1, w along y1 = world z, t along z1; origin 1 at 0): origins
    # 2, 3 (t = 0), 4 = 3 + d4 z1, 5 = 4 + d5 z4 with z4 = (s234, -c234, 0), 6 = 5 + d6 z5
    u2, w2 = a2 * c2, a2 * s2
    u3, w3 = u2 + a3 * c23, w2 + a3 * s23
    u5, w5 = u3 + d5 * s234, w3 - d5 * c234
    zu, zw, zt = -s5 * c234, -s5 * s234, c5  # z5 = -s5 x4 + c5 z1
    u6, w6, t6 = u5 + d6 * zu, w5 + d6 * zw, d4 + d6 * zt
    # TCP = o6 + tx x6 + ty y6 + tz z5 (x6 = c6 x5 + s6 y5, y6 = -s6 x5 + c6 y5,
    # x5 = c5 x4 + s5 z1, y5 = -z4)
    ax, ay = tx * c6 - ty * s6, tx * s6 + ty * c6
    ut = u6 + ax * c5 * c234 - ay * s234 + tz * zu
    wt = w6 + ax * c5 * s234 + ay * c234 + tz * zw
    tt = t6 + ax * s5 + tz * zt
    # the TCP's squared distance from each axis (1: along w through 0; 2, 3, 4: along t through
    # origins 1, 2, 3; 5: along z4 through origin 4; 6: along z5 through origin 5)
    du, dw, dt = ut - u3, wt - w3, tt - d4
    al = du * s234 - dw * c234
    t5 = du * du + dw * dw + dt * dt - al * al
    du, dw, dt = ut - u5, wt - w5, tt - d4
    al = du * zu + dw * zw + dt * zt
    t6_ = du * du + dw * dw + dt * dt - al * al
    tip = (ut * ut + tt * tt, ut * ut + wt * wt, (ut - u2) ** 2 + (wt - w2) ** 2,
           (ut - u3) ** 2 + (wt - w3) ** 2, t5, t6_)  # fmt: skip
    sq = math.sqrt
    # joint 1: origins 2 .. 6 at sqrt(u² + t²) (origin 4 and 5 have t = d4)
    o2, o3, o4 = abs(u2), abs(u3), sq(u3 * u3 + d4 * d4)
    o5, o6 = sq(u5 * u5 + d4 * d4), sq(u6 * u6 + t6 * t6)
    r1 = max(o2 + e2, max(o2, o3) + e3, o4 + e4, max(o4, o5) + e5,
             max(o5, o6, sq(max(tip[0], 0.0))) + e6)  # fmt: skip
    # joint 2: sqrt(u² + w²) (origins 3 and 4 alike)
    o2, o3 = sq(u2 * u2 + w2 * w2), sq(u3 * u3 + w3 * w3)
    o5, o6 = sq(u5 * u5 + w5 * w5), sq(u6 * u6 + w6 * w6)
    r2 = max(o2 + e2, max(o2, o3) + e3, o3 + e4, max(o3, o5) + e5,
             max(o5, o6, sq(max(tip[1], 0.0))) + e6)  # fmt: skip
    # joint 3: from origin 2 (on the axis)
    o3 = sq((u3 - u2) ** 2 + (w3 - w2) ** 2)
    o5, o6 = sq((u5 - u2) ** 2 + (w5 - w2) ** 2), sq((u6 - u2) ** 2 + (w6 - w2) ** 2)
    r3 = max(o3 + e3, o3 + e4, max(o3, o5) + e5, max(o5, o6, sq(max(tip[2], 0.0))) + e6)
    # joint 4: from origin 3 (origins 3 and 4 on the axis)
    o5, o6 = sq((u5 - u3) ** 2 + (w5 - w3) ** 2), sq((u6 - u3) ** 2 + (w6 - w3) ** 2)
    r4 = max(e4, o5 + e5, max(o5, o6, sq(max(tip[3], 0.0))) + e6)
    # joint 5: along z4 through origin 4 (origins 4 and 5 on the axis)
    du, dw, dt = u6 - u3, w6 - w3, t6 - d4
    al = du * s234 - dw * c234
    o6 = sq(max(du * du + dw * dw + dt * dt - al * al, 0.0))
    r5 = max(e5, max(o6, sq(max(t5, 0.0))) + e6)
    # joint 6: along z5 through origin 5 (origins 5 and 6 on the axis)
    r6 = sq(max(t6_, 0.0)) + e6
    for j, r in enumerate((r1, r2, r3, r4, r5, r6)):
        out[row, j] = r
        out[row, 6 + j] = sq(max(tip[j], 0.0))
    # x1 = (c1, s1, 0), z1 = (s1, -c1, 0)
    out[row, 12] = ut * c1 + tt * s1
    out[row, 13] = ut * s1 - tt * c1
    out[row, 14] = wt
    out[row, 15], out[row, 16] = zw, zt


@numba.njit(cache=True, error_model="numpy", inline="always")
def step_bounds(
    q: np.ndarray, a: int, b: int, geo: np.ndarray, ga: int, gb: int, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """The bounds of the step from waypoint ``a`` to ``b`` (joints ``q[a]``, ``q[b]``; levers
    ``geo[ga]``, ``geo[gb]``, :func:`waypoint_levers`): the whole-robot bound, then the
    flange-rigid one as ``out[1] + out[2] ρ + out[3] e``."""
    l1 = 0.0
    for j in range(6):
        l1 += abs(q[b, j] - q[a, j])
    # Lever arms inside the step (rigorous): a distal point's distance from axis j changes only
    # through the joints beyond j (turning about axis j keeps it, the joints before j move the
    # point and the axis alike), at a rate <= S_j = Σ_{k>j} |Δq_k| R_k. So inside the step
    # r_j(u) <= min(r_j(0) + u S_j, r_j(1) + (1 - u) S_j) <= max(r_j(0), r_j(1)) + S_j / 2
    # =: R_j, from joint 6 (S_6 = 0) down to joint 1.
    beyond = 0.0
    for j in range(5, -1, -1):
        r_j = max(geo[ga, j], geo[gb, j]) + 0.5 * beyond
        beyond += abs(q[b, j] - q[a, j]) * r_j
    total = beyond
    dq1, dq5, dq6 = q[b, 0] - q[a, 0], q[b, 4] - q[a, 4], q[b, 5] - q[a, 5]
    s234 = (q[b, 1] - q[a, 1]) + (q[b, 2] - q[a, 2]) + (q[b, 3] - q[a, 3])
    along, across = 0.0, 0.0
    for zw, zt in ((geo[ga, 15], geo[ga, 16]), (geo[gb, 15], geo[gb, 16])):
        along = max(along, abs(dq1 * zw + s234 * zt + dq6))
        sin0 = math.sqrt(max(1.0 - zw * zw, 0.0))
        sin1 = math.sqrt(max(1.0 - zt * zt, 0.0))
        across = max(across, abs(dq1) * sin0 + abs(s234) * sin1 + abs(dq5))
    chord = math.sqrt(
        (geo[gb, 12] - geo[ga, 12]) ** 2
        + (geo[gb, 13] - geo[ga, 13]) ** 2
        + (geo[gb, 14] - geo[ga, 14]) ** 2
    )
    # sup |t''| <= Σ_jk |Δq_j Δq_k| r_max(j,k), r_k the TCP's distance from axis k, which changes
    # by at most the step's whole bound from the nearer end
    curve, before = 0.0, 0.0
    for k in range(6):
        adq = abs(q[b, k] - q[a, k])
        r_k = max(geo[ga, 6 + k], geo[gb, 6 + k]) + total
        curve += r_k * adq * (adq + 2.0 * before)
        before += adq
    l1_sq = l1 * l1
    out[0] = total
    out[1] = chord + 0.5 * curve
    out[2] = along + l1_sq
    out[3] = across + l1_sq
