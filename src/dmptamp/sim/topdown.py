"""Closed-form IK of the UR5e for a gripper pointing straight down, compiled (numba).

The online path's IK: Hawkins' (2013) closed form (:mod:`dmptamp.sim.kinematics`) specialised to
a fixed, top-down orientation with a yaw, so that it needs no rotation matrix
(:func:`solve_topdown`), and the branch rule of :func:`~dmptamp.sim.kinematics.ur5e_ik_path` on
whole paths (:func:`topdown_ik_path`); :func:`topdown_path_steps` also gives the path's sweep
bounds (:mod:`dmptamp.sim.sweep`) in the same pass over the waypoints.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dmptamp.sim.kinematics import (
    BRANCH_SIGNS_NB,
    SAME_BRANCH_TOLERANCE,
    UR5E_A,
    UR5E_D,
    _select_kernel,
)
from dmptamp.sim.sweep import N_GEO, N_TRIG, step_bounds, waypoint_levers


@numba.njit(cache=True, error_model="numpy")
def topdown_ik_kernel(
    flange: np.ndarray, cy: np.ndarray, sy: np.ndarray, signs: np.ndarray, start: int, stop: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """:func:`~dmptamp.sim.kinematics.ur5e_ik_all` for a gripper pointing straight down, with
    the trigonometry (:func:`solve_topdown` per target and branch).

    Args:
        flange: Flange positions in the base frame, shape (n, 3) [m].
        cy: cos ψ per target, shape (n,).
        sy: sin ψ per target, shape (n,).
        signs: Branch signs (s1, s5, s3), shape (b, 3).
        start: First target solved.
        stop: One past the last.

    Returns:
        ``(qs, ok, trig)`` of shapes (stop - start, b, 6) [rad] wrapped to [-π, π),
        (stop - start, b) and (stop - start, b, 12) (:func:`~dmptamp.sim.sweep.joint_trig`'s
        columns).
    """
    n, nb = stop - start, signs.shape[0]
    qs = np.empty((n, nb, 6))
    ok = np.ones((n, nb), dtype=np.bool_)
    trig = np.empty((n, nb, N_TRIG))
    q = np.empty(6)
    tr = np.empty(N_TRIG)
    for i in range(n):
        px, py, pz = flange[start + i, 0], flange[start + i, 1], flange[start + i, 2]
        for k in range(nb):
            ok[i, k] = solve_topdown(
                px, py, pz, cy[start + i], sy[start + i], signs[k, 0], signs[k, 1], signs[k, 2],
                q, tr,
            )  # fmt: skip
            for j in range(6):
                qs[i, k, j] = q[j]
            for j in range(N_TRIG):
                trig[i, k, j] = tr[j]
    return qs, ok, trig


@numba.njit(cache=True, error_model="numpy", inline="always")
def solve_topdown(
    px: float,
    py: float,
    pz: float,
    c: float,
    s: float,
    s1: float,
    s5: float,
    s3: float,
    q: np.ndarray,
    trig: np.ndarray,
) -> bool:  # pragma: no cover - compiled
    """One branch of the closed form for a gripper pointing straight down.

    The flange's axes in the base frame are x6 = (-sin ψ, cos ψ, 0), y6 = (cos ψ, sin ψ, 0),
    z6 = (0, 0, -1) for yaw ψ (:func:`dmptamp.sim.ik.flange_targets`, an arm base that is not
    rotated). Hawkins' (2013) closed form then needs no rotation matrix, and the angles come
    from one ``atan2`` or ``acos`` each (θ4 from θ2 + θ3 + θ4): the same formulas as
    :func:`~dmptamp.sim.kinematics._ik_kernel` with the sums of angles taken by their sines and
    cosines (a test compares the two).

    Args:
        px: The flange's position in the base frame, x [m].
        py: ... y.
        pz: ... z.
        c: cos ψ.
        s: sin ψ.
        s1: The shoulder's branch sign.
        s5: The wrist's.
        s3: The elbow's.
        q: The joints, wrapped to [-π, π) (6,), written.
        trig: Their trigonometry (:func:`~dmptamp.sim.sweep.joint_trig`'s columns, 12,), written.

    Returns:
        Whether the branch exists (target within reach, not at the wrist singularity).
    """
    d1, d4, d5, d6 = UR5E_D[0], UR5E_D[3], UR5E_D[4], UR5E_D[5]
    a2, a3 = UR5E_A[1], UR5E_A[2]
    pi, two_pi = math.pi, 2.0 * math.pi
    # θ1 = ψ05 + s1 φ + π/2, ψ05 the wrist centre's azimuth and cos φ = d4 / its radius
    p05x, p05y, p05z = px, py, pz + d6
    r = math.sqrt(p05x * p05x + p05y * p05y)
    ratio = d4 / max(r, 1e-12)
    good = abs(ratio) <= 1.0
    cphi = min(max(ratio, -1.0), 1.0)
    sphi = math.sqrt(max(1.0 - cphi * cphi, 0.0))
    cpsi, spsi = (p05x / r, p05y / r) if r > 0.0 else (1.0, 0.0)
    ca = cpsi * cphi - s1 * spsi * sphi  # cos(ψ05 + s1 φ)
    sa = spsi * cphi + s1 * cpsi * sphi
    c1, sn1 = -sa, ca
    th1 = math.atan2(sn1, c1)
    arg5 = (px * sn1 - py * c1 - d4) / d6
    good = good and abs(arg5) <= 1.0
    cn5 = min(max(arg5, -1.0), 1.0)
    th5 = s5 * math.acos(cn5)
    sn5 = s5 * math.sqrt(max(1.0 - cn5 * cn5, 0.0))
    good = good and abs(sn5) > 1e-6
    sn5s = sn5 if abs(sn5) > 1e-6 else 1e-6
    # θ6 from the base axes seen from the flange (R00 = -s, R10 = c, R01 = c, R11 = s)
    num = (-c * sn1 + s * c1) / sn5s
    den = (-s * sn1 - c * c1) / sn5s
    th6 = math.atan2(num, den)
    h6 = math.sqrt(num * num + den * den)
    c6, sn6 = den / h6, num / h6
    # x5 = c6 x6 - s6 y6, y5 = s6 x6 + c6 y6, x4 = c5 x5 - s5 z6, o4 = p05 + d5 y5
    x5x, x5y = -c6 * s - sn6 * c, c6 * c - sn6 * s
    y5x, y5y = -sn6 * s + c6 * c, sn6 * c + c6 * s
    x4x, x4y, x4z = cn5 * x5x, cn5 * x5y, sn5
    p14x = c1 * (p05x + d5 * y5x) + sn1 * (p05y + d5 * y5y)
    p14y = p05z - d1
    arg3 = (p14x * p14x + p14y * p14y - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    good = good and abs(arg3) <= 1.0
    c3 = min(max(arg3, -1.0), 1.0)
    th3 = s3 * math.acos(c3)
    sn3 = s3 * math.sqrt(max(1.0 - c3 * c3, 0.0))
    # θ2 = atan2(p14y, p14x) - atan2(a3 s3, a2 + a3 c3), as one atan2
    big_a, big_b = a3 * sn3, a2 + a3 * c3
    yy, xx = p14y * big_b - p14x * big_a, p14x * big_b + p14y * big_a
    th2 = math.atan2(yy, xx)
    h2 = math.sqrt(xx * xx + yy * yy)
    c2, sn2 = (xx / h2, yy / h2) if h2 > 0.0 else (1.0, 0.0)
    # θ2 + θ3 + θ4 from x4 in frame 1
    yz, xz = x4z, c1 * x4x + sn1 * x4y
    th234 = math.atan2(yz, xz)
    h4 = math.sqrt(xz * xz + yz * yz)
    c234, s234 = (xz / h4, yz / h4) if h4 > 0.0 else (1.0, 0.0)
    th4 = th234 - th2 - th3
    # wrap to [-π, π) (atan2 and ± acos lie in [-π, π] already)
    q[0] = th1 - two_pi if th1 >= pi else th1
    q[1] = th2 - two_pi if th2 >= pi else th2
    q[2] = th3 - two_pi if th3 >= pi else th3
    q[3] = th4 - two_pi * math.floor((th4 + pi) / two_pi)
    q[4] = th5 - two_pi if th5 >= pi else th5
    q[5] = th6 - two_pi if th6 >= pi else th6
    trig[0], trig[1], trig[2], trig[3] = c1, sn1, c2, sn2
    trig[4], trig[5], trig[6], trig[7] = cn5, sn5, c6, sn6
    trig[8] = c2 * c3 - sn2 * sn3
    trig[9] = sn2 * c3 + c2 * sn3
    trig[10], trig[11] = c234, s234
    return good


@numba.njit(cache=True, error_model="numpy")
def _branch_of_kernel(q: np.ndarray, p05x: float, p05y: float) -> int:  # pragma: no cover
    """:func:`~dmptamp.sim.kinematics.branch_of` for a wrist centre at (p05x, p05y) in the base
    frame."""
    psi = math.atan2(p05y, p05x)
    phi = math.acos(max(-1.0, min(1.0, UR5E_D[3] / max(math.hypot(p05x, p05y), 1e-12))))
    pi, two_pi = math.pi, 2.0 * math.pi
    off_plus = abs((q[0] - (psi + phi + pi / 2) + pi) % two_pi - pi)
    off_minus = abs((q[0] - (psi - phi + pi / 2) + pi) % two_pi - pi)
    s1 = off_plus <= off_minus
    s5 = (q[4] + pi) % two_pi - pi >= 0.0
    s3 = (q[2] + pi) % two_pi - pi >= 0.0
    return 4 * (0 if s1 else 1) + 2 * (0 if s5 else 1) + (0 if s3 else 1)


@numba.njit(cache=True, error_model="numpy")
def _wrapped_dist(a: np.ndarray, b: np.ndarray) -> float:  # pragma: no cover - compiled
    pi, two_pi = math.pi, 2.0 * math.pi
    total = 0.0
    for j in range(6):
        d = (a[j] - b[j] + pi) % two_pi - pi
        total += d * d
    return math.sqrt(total)


@numba.njit(cache=True, error_model="numpy")
def topdown_ik_path(
    tips: np.ndarray,
    yaws: np.ndarray,
    tcp: np.ndarray,
    base_p: np.ndarray,
    q_start: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_step: float,
) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover - compiled
    """:func:`~dmptamp.sim.kinematics.ur5e_ik_path` for top-down TCP targets, with the path's
    trigonometry.

    The same branch rule: ``q_start``'s own branch (:func:`~dmptamp.sim.kinematics.branch_of`)
    along the whole path if its first waypoint lies within
    :data:`~dmptamp.sim.kinematics.SAME_BRANCH_TOLERANCE` of ``q_start``, else the branch of the
    first waypoint nearest ``q_start``; if that branch breaks, all 8 are tried
    (:func:`~dmptamp.sim.kinematics.select_branch`).

    Args:
        tips: TCP positions in the world, shape (n, 3) [m].
        yaws: Yaw of the closing axis from world Y, shape (n,) [rad].
        tcp: The TCP in the flange frame (translation), shape (3,) [m].
        base_p: The arm base's position in the world (its axes are the world's), shape (3,) [m].
        q_start: Reference configuration, shape (6,) [rad].
        lo: Lower joint limits, shape (6,) [rad].
        hi: Upper joint limits, shape (6,) [rad].
        max_step: Largest joint change between waypoints [rad].

    Returns:
        ``(qs, trig, i_failed)``: the joint path (n, 6) and its trigonometry (n, 12), or on
        failure empty arrays and the first waypoint no branch passes (else -1).
    """
    n = tips.shape[0]
    flange = np.empty((n, 3))
    cy, sy = np.empty(n), np.empty(n)
    tx, ty, tz = tcp[0], tcp[1], tcp[2]
    for i in range(n):
        c, s = math.cos(yaws[i]), math.sin(yaws[i])
        cy[i], sy[i] = c, s
        # the flange sits at tip - R t, R = Rz(yaw) FLANGE_DOWN (flange_targets)
        flange[i, 0] = tips[i, 0] + s * tx - c * ty - base_p[0]
        flange[i, 1] = tips[i, 1] - c * tx - s * ty - base_p[1]
        flange[i, 2] = tips[i, 2] + tz - base_p[2]
    signs = BRANCH_SIGNS_NB
    b = _branch_of_kernel(q_start, flange[0, 0], flange[0, 1])
    qs_b, ok_b, trig_b = topdown_ik_kernel(flange, cy, sy, signs[b : b + 1], 0, n)
    if not (ok_b[0, 0] and _wrapped_dist(qs_b[0, 0], q_start) < SAME_BRANCH_TOLERANCE):
        q0, ok0, _ = topdown_ik_kernel(flange, cy, sy, signs, 0, 1)
        best, best_dist = -1, np.inf
        for k in range(8):
            if ok0[0, k]:
                dist = _wrapped_dist(q0[0, k], q_start)
                if dist < best_dist:
                    best, best_dist = k, dist
        b = best
        if b >= 0:
            qs_b, ok_b, trig_b = topdown_ik_kernel(flange, cy, sy, signs[b : b + 1], 0, n)
    if b >= 0:
        un, chosen, _ = _select_kernel(qs_b, ok_b, q_start, lo, hi, max_step)
        if chosen >= 0:
            return un[:, 0, :].copy(), trig_b[:, 0, :].copy(), -1
    qs_all, ok_all, trig_all = topdown_ik_kernel(flange, cy, sy, signs, 0, n)
    un, chosen, i_failed = _select_kernel(qs_all, ok_all, q_start, lo, hi, max_step)
    if chosen < 0:
        return np.empty((0, 6)), np.empty((0, N_TRIG)), i_failed
    return un[:, chosen, :].copy(), trig_all[:, chosen, :].copy(), -1


@numba.njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def topdown_path_steps(
    tips: np.ndarray,
    yaw0: float,
    yaw1: float,
    tcp: np.ndarray,
    base_p: np.ndarray,
    q_start: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_step: float,
    extent: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover - compiled
    """:func:`topdown_ik_path` and the path's sweep bounds in one pass over the waypoints
    (``extent``: the links' extents, :func:`~dmptamp.sim.sweep.sweep_bounds`).

    The yaw runs linearly from ``yaw0`` to ``yaw1`` (as ``numpy.linspace``). On the branch the
    first waypoint picks (the rule of :func:`topdown_ik_path`) each waypoint is solved,
    unwrapped, checked and turned into its levers (:func:`~dmptamp.sim.sweep.waypoint_levers`)
    and its step's bounds (:func:`~dmptamp.sim.sweep.step_bounds`) at once, so nothing but the
    path and the bounds is stored. A branch that breaks (a missing waypoint, a jump, the joint
    limits) hands over to :func:`topdown_ik_path`, which tries all 8 as
    :func:`~dmptamp.sim.kinematics.select_branch` does; the result is the same either way.

    Returns:
        ``(qs, steps, i_failed)``: the joint path (n, 6); per step its whole-robot bound and the
        flange-rigid bound's terms (:func:`~dmptamp.sim.sweep.step_bounds`), shape (n - 1, 4);
        the first waypoint no branch passes, or -1.
    """
    n = tips.shape[0]
    two_pi = 2.0 * math.pi
    tx, ty, tz = tcp[0], tcp[1], tcp[2]
    inc = 1.0 / (n - 1) if n > 1 else 0.0
    signs = BRANCH_SIGNS_NB
    qw = np.empty(6)  # this waypoint's solution, wrapped
    qw_prev = np.empty(6)
    trig2 = np.empty((1, N_TRIG))
    trig = trig2[0]
    geo = np.empty((2, N_GEO))
    parts = np.empty(4)
    un = np.empty((n, 6))
    steps = np.empty((max(n - 1, 0), 4))
    mn = np.empty(6)
    mx = np.empty(6)
    b = -1
    good = True
    for i in range(n):
        yaw = yaw0 + (yaw1 - yaw0) * (1.0 if i == n - 1 else i * inc)
        c, s = math.cos(yaw), math.sin(yaw)
        px = tips[i, 0] + s * tx - c * ty - base_p[0]
        py = tips[i, 1] - c * tx - s * ty - base_p[1]
        pz = tips[i, 2] + tz - base_p[2]
        if i == 0:
            b = _branch_of_kernel(q_start, px, py)
            ok = solve_topdown(px, py, pz, c, s, signs[b, 0], signs[b, 1], signs[b, 2], qw, trig)
            if not (ok and _wrapped_dist(qw, q_start) < SAME_BRANCH_TOLERANCE):
                b, best = -1, np.inf
                for k in range(8):
                    if solve_topdown(px, py, pz, c, s, signs[k, 0], signs[k, 1], signs[k, 2],
                                     qw, trig):  # fmt: skip
                        dist = _wrapped_dist(qw, q_start)
                        if dist < best:
                            b, best = k, dist
                if b < 0:
                    good = False
                    break
                solve_topdown(px, py, pz, c, s, signs[b, 0], signs[b, 1], signs[b, 2], qw, trig)
            for j in range(6):
                un[0, j] = qw[j] + two_pi * np.rint((q_start[j] - qw[j]) / two_pi)
                mn[j] = mx[j] = un[0, j]
        else:
            if not solve_topdown(px, py, pz, c, s, signs[b, 0], signs[b, 1], signs[b, 2], qw,
                                 trig):  # fmt: skip
                good = False
                break
            for j in range(6):
                dq = qw[j] - qw_prev[j]
                st = dq - two_pi * np.rint(dq / two_pi)
                if abs(st) > max_step:
                    good = False
                un[i, j] = un[i - 1, j] + st
                mn[j], mx[j] = min(mn[j], un[i, j]), max(mx[j], un[i, j])
            if not good:
                break
        for j in range(6):
            qw_prev[j] = qw[j]
        cur = i % 2
        waypoint_levers(trig2, 0, tcp, extent, geo, cur)
        if i > 0:
            step_bounds(un, i - 1, i, geo, 1 - cur, cur, parts)
            for j in range(4):
                steps[i - 1, j] = parts[j]
    if good:
        # shift a joint by one turn if that brings the whole branch inside its limits
        for j in range(6):
            if mn[j] < lo[j] or mx[j] > hi[j]:
                for shift in (two_pi, -two_pi):
                    if mn[j] + shift >= lo[j] and mx[j] + shift <= hi[j]:
                        for i in range(n):
                            un[i, j] += shift
                        mn[j], mx[j] = mn[j] + shift, mx[j] + shift
                        break
            if mn[j] < lo[j] or mx[j] > hi[j]:
                good = False
    if good:
        return un, steps, -1
    # the branch broke: every branch, as select_branch does
    yaws = np.empty(n)
    for i in range(n):
        yaws[i] = yaw0 + (yaw1 - yaw0) * (1.0 if i == n - 1 else i * inc)
    qs, trig_all, i_failed = topdown_ik_path(tips, yaws, tcp, base_p, q_start, lo, hi, max_step)
    if i_failed >= 0:
        return qs, np.empty((0, 4)), i_failed
    for i in range(n):
        waypoint_levers(trig_all, i, tcp, extent, geo, i % 2)
        if i > 0:
            step_bounds(qs, i - 1, i, geo, (i - 1) % 2, i % 2, parts)
            for j in range(4):
                steps[i - 1, j] = parts[j]
    return qs, steps, -1
