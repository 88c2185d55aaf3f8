"""Inverse kinematics of the arm: a closed form for the UR5e and a differential-IK fallback.

Two solvers sit behind a registry by name (:data:`IK_SOLVERS`):

* ``"analytic_ur5e"``: the closed-form inverse kinematics of the UR arms after K. P. Hawkins,
  *Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10 Arms*, Georgia Tech, 2013,
  with the UR5e's Denavit-Hartenberg parameters measured from the Menagerie model (its joint zeros
  equal the DH zeros and ``attachment_site`` is the DH flange frame; a test checks this). All eight
  solution branches of every waypoint are computed at once in numpy; the executed branch is the one
  closest to the start configuration, unwrapped along the path so that it stays continuous.
* ``"mink"``: differential IK with mink (``FrameTask`` + ``ConfigurationLimit``, daqp), warm-started
  waypoint after waypoint, for arms without a closed form. It lives in :mod:`dmptamp.sim.world`
  because it needs the MuJoCo model.

Notation: ``T06`` is the flange pose in the arm's base frame (4x4); ``qs`` joint trajectories of
shape (n, 6) [rad]; a *branch* is one of the 8 sign choices (shoulder, wrist, elbow).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# UR5e DH parameters as the Menagerie MJCF encodes them (body offsets of ur5e.xml) [m].
UR5E_D = np.array([0.163, 0.0, 0.0, 0.134, 0.1, 0.1])
UR5E_A = np.array([0.0, -0.425, -0.392, 0.0, 0.0, 0.0])
UR5E_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

# The 8 branches as signs (shoulder, wrist, elbow), in a fixed order.
BRANCH_SIGNS = np.array(
    [(s1, s5, s3) for s1 in (1.0, -1.0) for s5 in (1.0, -1.0) for s3 in (1.0, -1.0)]
)


def _dh(theta: np.ndarray, i: int) -> np.ndarray:
    """DH transforms of joint ``i`` for angles ``theta`` of any shape S -> (S..., 4, 4)."""
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(UR5E_ALPHA[i]), np.sin(UR5E_ALPHA[i])
    out = np.zeros((*np.shape(theta), 4, 4))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s * ca
    out[..., 0, 2] = s * sa
    out[..., 0, 3] = UR5E_A[i] * c
    out[..., 1, 0] = s
    out[..., 1, 1] = c * ca
    out[..., 1, 2] = -c * sa
    out[..., 1, 3] = UR5E_A[i] * s
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = UR5E_D[i]
    out[..., 3, 3] = 1.0
    return out


def ur5e_frames(qs: np.ndarray) -> np.ndarray:
    """All DH frames of the UR5e along a trajectory.

    Args:
        qs: Joint angles, shape (n, 6) [rad].

    Returns:
        ``frame_k2base`` for k = 0..6, shape (n, 7, 4, 4); joint j (1..6) turns about the z axis
        of frame j - 1, and frame 6 is the flange.
    """
    qs = np.asarray(qs, dtype=float)
    out = np.zeros((len(qs), 7, 4, 4))
    out[:, 0] = np.eye(4)
    for i in range(6):
        out[:, i + 1] = out[:, i] @ _dh(qs[:, i], i)
    return out


def sweep_bounds(qs: np.ndarray, flange2tcp: np.ndarray, extent: float) -> np.ndarray:
    """Upper bounds on how far any point of the arm, gripper or held cube moves per step.

    Joint j moves a point by at most ``|Δq_j| r_j``, with ``r_j`` the largest distance of the
    distal chain from its axis: distance to a line is convex, so the largest distance over each
    link lies at the frame origins, and the TCP plus ``extent`` covers the gripper and the cube.

    The distances are invariant under joint 1's rotation, so the frame origins and the TCP are
    computed in closed form in frame 1's axes (u along x1, w along y1 = world z, t along z1; the
    axes of joints 2 to 4 are parallel to z1), with the same DH parameters as :func:`ur5e_frames`
    (``tests/sim/test_kinematics.py`` compares the two).

    Args:
        qs: Joint trajectory, shape (n, 6) [rad].
        flange2tcp: The TCP in the flange frame, shape (4, 4).
        extent: Largest distance of any robot point from the nearest of the frame origins and
            the TCP [m].

    Returns:
        Bounds, shape (n - 1,) [m].
    """
    q = np.asarray(qs, dtype=float)
    a2, a3 = UR5E_A[1], UR5E_A[2]
    d4, d5, d6 = UR5E_D[3], UR5E_D[4], UR5E_D[5]
    q156 = q[:, [1, 4, 5]].T  # the joints whose own angle enters (2, 5, 6), as rows
    c, s = np.cos(q156), np.sin(q156)
    th23 = q[:, 1] + q[:, 2]
    th234 = th23 + q[:, 3]
    c23, s23 = np.cos(th23), np.sin(th23)
    c234, s234 = np.cos(th234), np.sin(th234)
    c5, s5, c6, s6 = c[1], s[1], c[2], s[2]
    # origins 2 and 3 (in the plane t = 0), 4 = 3 + d4 z1, 5 = 4 + d5 z4 with z4 = (s234, -c234, 0)
    u2, w2 = a2 * c[0], a2 * s[0]
    u3, w3 = u2 + a3 * c23, w2 + a3 * s23
    u5, w5 = u3 + d5 * s234, w3 - d5 * c234
    zu, zw, zt = -s5 * c234, -s5 * s234, c5  # z5 = -s5 x4 + c5 z1
    u6, w6, t6 = u5 + d6 * zu, w5 + d6 * zw, d4 + d6 * zt
    # TCP = o6 + tx x6 + ty y6 + tz z5 with x6 = c6 x5 + s6 y5, y6 = -s6 x5 + c6 y5,
    # x5 = c5 x4 + s5 z1, y5 = -z4
    tx, ty, tz = flange2tcp[:3, 3]
    ax, ay = tx * c6 - ty * s6, tx * s6 + ty * c6  # TCP - o6 = ax x5 + ay y5 + tz z5
    ut = u6 + ax * c5 * c234 - ay * s234 + tz * zu
    wt = w6 + ax * c5 * s234 + ay * c234 + tz * zw
    tt = t6 + ax * s5 + tz * zt
    # Squared distances of the points (origins 2, 3, 4 = 3 + d4 t, 5, 6 and the TCP) from each
    # axis, as elementwise maxima over (n,) vectors; a point nearer every axis than another
    # point is left out (origin 3 for joint 1, origin 4 for joints 2 to 4: same u, w as 3).
    mx = np.maximum
    r_sq = np.empty((6, len(q)))
    d4_sq = d4 * d4
    # joint 1: the world z axis through origin 1 (distance² u² + t²)
    r_sq[0] = mx(
        mx(u2 * u2, u3 * u3 + d4_sq), mx(u5 * u5 + d4_sq, mx(u6 * u6 + t6 * t6, ut * ut + tt * tt))
    )
    # joint 2: along z1 through origin 1 (u² + w²)
    r_sq[1] = mx(
        mx(u2 * u2 + w2 * w2, u3 * u3 + w3 * w3),
        mx(u5 * u5 + w5 * w5, mx(u6 * u6 + w6 * w6, ut * ut + wt * wt)),
    )

    def sq_planar(au: Any, aw: Any, bu: Any, bw: Any) -> Any:
        du, dw = bu - au, bw - aw
        return du * du + dw * dw

    r_sq[2] = mx(  # joint 3: along z1 through origin 2
        mx(sq_planar(u2, w2, u3, w3), sq_planar(u2, w2, u5, w5)),
        mx(sq_planar(u2, w2, u6, w6), sq_planar(u2, w2, ut, wt)),
    )
    r_sq[3] = mx(  # joint 4: along z1 through origin 3
        sq_planar(u3, w3, u5, w5), mx(sq_planar(u3, w3, u6, w6), sq_planar(u3, w3, ut, wt))
    )

    def sq_to_axis(du: Any, dw: Any, dt: Any, au: Any, aw: Any, at: Any) -> Any:
        along = du * au + dw * aw + dt * at
        return du * du + dw * dw + dt * dt - along * along

    r_sq[4] = mx(  # joint 5: along z4 through origin 4 (origin 5 lies on it)
        sq_to_axis(u6 - u3, w6 - w3, t6 - d4, s234, -c234, 0.0),
        sq_to_axis(ut - u3, wt - w3, tt - d4, s234, -c234, 0.0),
    )
    r_sq[5] = sq_to_axis(ut - u5, wt - w5, tt - d4, zu, zw, zt)  # joint 6: along z5
    r = np.sqrt(mx(r_sq, 0.0)) + extent  # (6, n)
    lever = mx(r[:, :-1], r[:, 1:])
    return (np.abs(np.diff(q, axis=0)) * lever.T).sum(axis=1)


def ur5e_fk(qs: np.ndarray) -> np.ndarray:
    """Flange poses of the UR5e in its base frame.

    Args:
        qs: Joint angles, shape (..., 6) [rad].

    Returns:
        Transforms ``flange2base``, shape (..., 4, 4).
    """
    qs = np.asarray(qs, dtype=float)
    T = _dh(qs[..., 0], 0)
    for i in range(1, 6):
        T = T @ _dh(qs[..., i], i)
    return T


def ur5e_ik_all(
    T06: np.ndarray, branches: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The closed-form solutions for each target flange pose (Hawkins 2013).

    Args:
        T06: Target flange poses in the base frame, shape (n, 4, 4).
        branches: Indices into :data:`BRANCH_SIGNS` to solve for (default all 8).

    Returns:
        ``(qs, ok)``: joint angles of shape (n, b, 6) [rad] wrapped to [-π, π), and a boolean mask
        (n, b) of the branches that exist (target within reach, not at the wrist singularity).
    """
    d4, d6 = UR5E_D[3], UR5E_D[5]
    a2, a3 = UR5E_A[1], UR5E_A[2]
    n = T06.shape[0]
    R = T06[:, :3, :3]
    p = T06[:, :3, 3]
    signs = BRANCH_SIGNS if branches is None else BRANCH_SIGNS[branches]
    nb = len(signs)
    s1 = signs[:, 0][None, :]
    s5 = signs[:, 1][None, :]
    s3 = signs[:, 2][None, :]
    ok = np.ones((n, nb), dtype=bool)

    # θ1 from the wrist centre p05 (Hawkins eq. for the shoulder).
    p05 = p - d6 * R[:, :, 2]
    r05 = np.hypot(p05[:, 0], p05[:, 1])
    ratio = d4 / np.maximum(r05, 1e-12)
    ok &= (np.abs(ratio) <= 1.0)[:, None]
    phi = np.arccos(np.clip(ratio, -1.0, 1.0))
    psi = np.arctan2(p05[:, 1], p05[:, 0])
    th1 = psi[:, None] + s1 * phi[:, None] + np.pi / 2
    c1, sn1 = np.cos(th1), np.sin(th1)

    # θ5 from the flange position projected on the shoulder's normal.
    arg5 = (p[:, 0, None] * sn1 - p[:, 1, None] * c1 - d4) / d6
    ok &= np.abs(arg5) <= 1.0
    th5 = s5 * np.arccos(np.clip(arg5, -1.0, 1.0))
    sn5 = np.sin(th5)
    ok &= np.abs(sn5) > 1e-6
    sn5_safe = np.where(np.abs(sn5) > 1e-6, sn5, 1e-6)

    # θ6 from the base axes seen from the flange.
    x0x, x0y = R[:, 0, 0, None], R[:, 0, 1, None]
    y0x, y0y = R[:, 1, 0, None], R[:, 1, 1, None]
    th6 = np.arctan2((-x0y * sn1 + y0y * c1) / sn5_safe, (x0x * sn1 - y0x * c1) / sn5_safe)

    # Planar 3R problem for θ2, θ3, θ4, in frame 1: only T14's x-y translation and first
    # column are needed, so they are formed from the flange axes (x6, y6, z6 = columns of R)
    # instead of the products T01⁻¹ T06 (T45 T56)⁻¹. With α5 = -π/2, α6 = 0 and a5 = a6 = 0:
    # x5 = c6 x6 - s6 y6, y5 = s6 x6 + c6 y6, z5 = z6; z4 = -y5, x4 = c5 x5 - s5 z5;
    # o4 = o5 - d5 z4 = p05 + d5 y5. Frame 1 has x1 = (c1, s1, 0), y1 = world z, origin d1 up.
    d1, d5 = UR5E_D[0], UR5E_D[4]
    c6, sn6 = np.cos(th6), np.sin(th6)
    cn5 = np.cos(th5)
    x6, y6, z6 = R[:, :, 0, None], R[:, :, 1, None], R[:, :, 2, None]  # (n, 3, 1)
    x5 = c6[:, None] * x6 - sn6[:, None] * y6  # (n, 3, b)
    y5 = sn6[:, None] * x6 + c6[:, None] * y6
    x4 = cn5[:, None] * x5 - sn5[:, None] * z6
    o4 = p05[:, :, None] + d5 * y5
    # The three parallel axes make a planar 2R arm in frame 1's x-y plane.
    p14x = c1 * o4[:, 0] + sn1 * o4[:, 1]
    p14y = o4[:, 2] - d1
    r14_sq = p14x**2 + p14y**2
    arg3 = (r14_sq - a2**2 - a3**2) / (2 * a2 * a3)
    ok &= np.abs(arg3) <= 1.0
    th3 = s3 * np.arccos(np.clip(arg3, -1.0, 1.0))
    th2 = np.arctan2(p14y, p14x) - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
    # T14's rotation is Rz(θ2 + θ3 + θ4) Rx(α4): its first column gives the sum of the three
    th4 = np.arctan2(x4[:, 2], c1 * x4[:, 0] + sn1 * x4[:, 1]) - th2 - th3
    qs = np.stack([th1, th2, th3, th4, th5, th6], axis=-1)
    qs = (qs + np.pi) % (2 * np.pi) - np.pi  # wrap to [-π, π)
    return qs, ok


def select_branch(
    qs_all: np.ndarray,
    ok: np.ndarray,
    q_start: np.ndarray,
    limits: np.ndarray,
    max_step: float = 0.5,
) -> tuple[np.ndarray | None, int | None, str]:
    """Pick one continuous solution branch along a path.

    Every branch is unwrapped along the path (as ``np.unwrap``), shifted by whole turns to start
    nearest ``q_start`` and to fit the joint limits; the feasible branch whose first configuration
    is nearest ``q_start`` wins.

    Args:
        qs_all: Solutions, shape (n, b, 6) [rad] (b branches, usually 8).
        ok: Existence mask, shape (n, b).
        q_start: Reference configuration, shape (6,) [rad].
        limits: Joint limits, shape (6, 2) [rad].
        max_step: Largest joint change between waypoints allowed on one branch [rad].

    Returns:
        ``(qs, i_failed, message)``: the joint trajectory (n, 6) or None, and on failure the index
        of the first waypoint that no branch could pass.
    """
    n, nb = qs_all.shape[:2]
    two_pi = 2 * np.pi
    # Unwrap (as np.unwrap: each step by the whole turns that bring it into [-π, π]) and shift
    # by whole turns to start nearest q_start, in one sum of turns per waypoint.
    dq = np.diff(qs_all, axis=0)  # (n - 1, b, 6)
    wraps = np.rint(dq / two_pi)
    turns = np.empty_like(qs_all)
    turns[0] = np.rint((q_start[None, :] - qs_all[0]) / two_pi)
    np.subtract(turns[0], np.cumsum(wraps, axis=0), out=turns[1:])
    un = qs_all + two_pi * turns
    lo, hi = limits[:, 0], limits[:, 1]
    # Shift a joint by one turn if that brings the whole branch inside its limits (decided on
    # each joint's range along the path: adding a constant keeps the order of floats).
    mn, mx = un.min(axis=0), un.max(axis=0)  # (b, 6)
    out = (mn < lo) | (mx > hi)
    if out.any():
        for shift in (two_pi, -two_pi):
            fix = out & (mn + shift >= lo) & (mx + shift <= hi)
            if fix.any():
                un = un + np.where(fix, shift, 0.0)[None]
                mn, mx = un.min(axis=0), un.max(axis=0)
                out = (mn < lo) | (mx > hi)
    # steps between waypoints: the unwrapped differences (the shifts are constant per joint)
    small = np.abs(dq - two_pi * wraps) <= max_step  # (n - 1, b, 6)
    full = ok.all(axis=0) & ~out.any(axis=-1) & small.all(axis=(0, 2))
    if not full.any():
        within = ((un >= lo) & (un <= hi)).all(axis=-1)  # (n, b)
        step_ok = np.ones((n, nb), dtype=bool)
        step_ok[1:] = small.all(axis=-1)
        good = ok & within & step_ok
        # The failing waypoint is the furthest that any branch reaches.
        i_failed = int(np.argmax(~good, axis=0).max())
        return None, i_failed, f"no continuous IK branch beyond waypoint {i_failed}"
    dist = np.linalg.norm(un[0] - q_start[None, :], axis=-1)
    dist = np.where(full, dist, np.inf)
    b = int(np.argmin(dist))
    return un[:, b, :], None, ""


def ur5e_ik_path(
    T06: np.ndarray, q_start: np.ndarray, limits: np.ndarray, max_step: float = 0.5
) -> tuple[np.ndarray | None, int | None, str]:
    """IK of a whole path on the branch that starts nearest ``q_start``.

    Solves the first waypoint for all 8 branches, then the whole path for the nearest one only
    (8x less work); if that branch breaks (limits, a singularity, a jump), all 8 are tried.

    Args:
        T06: Flange poses in the base frame, shape (n, 4, 4).
        q_start: Reference configuration, shape (6,) [rad].
        limits: Joint limits, shape (6, 2) [rad].
        max_step: Largest joint change between waypoints [rad].

    Returns:
        As :func:`select_branch`.
    """
    # Usually the path starts where the arm is: q_start's own branch then solves the first
    # waypoint within a few mrad of it, and no other branch can be nearer.
    b = branch_of(q_start, T06[0])
    qs_b, ok_b = ur5e_ik_all(T06, np.array([b]))
    if not (ok_b[0, 0] and _wrapped_distance(qs_b[0, 0], q_start) < SAME_BRANCH_TOLERANCE):
        q0, ok0 = ur5e_ik_all(T06[:1])
        if not ok0[0].any():
            qs_all, ok = ur5e_ik_all(T06)
            return select_branch(qs_all, ok, q_start, limits, max_step)
        dist = np.where(ok0[0], _wrapped_distance(q0[0], q_start), np.inf)
        b = int(np.argmin(dist))
        qs_b, ok_b = ur5e_ik_all(T06, np.array([b]))
    qs, _, _ = select_branch(qs_b, ok_b, q_start, limits, max_step)
    if qs is not None:
        return qs, None, ""
    qs_all, ok = ur5e_ik_all(T06)
    return select_branch(qs_all, ok, q_start, limits, max_step)


#: Joint distance [rad] under which a waypoint's solution counts as lying on q_start's branch.
SAME_BRANCH_TOLERANCE = 0.05


def _wrapped_distance(qs: np.ndarray, q: np.ndarray) -> Any:
    """Euclidean joint distance with every difference wrapped into [-π, π) [rad]."""
    return np.linalg.norm((qs - q + np.pi) % (2 * np.pi) - np.pi, axis=-1)


def branch_of(q: np.ndarray, T06: np.ndarray) -> int:
    """The index into :data:`BRANCH_SIGNS` of the branch that ``q`` lies on for the pose ``T06``.

    The elbow and wrist signs are those of θ3 and θ5 (each solved as ± an arccos); the shoulder
    sign is the one of the two θ1 solutions for ``T06``'s wrist centre nearer ``q``'s θ1.

    Args:
        q: Joints, shape (6,) [rad].
        T06: A flange pose in the base frame, shape (4, 4).
    """
    p05 = T06[:3, 3] - UR5E_D[5] * T06[:3, 2]
    psi = math.atan2(p05[1], p05[0])
    phi = math.acos(max(-1.0, min(1.0, UR5E_D[3] / max(math.hypot(p05[0], p05[1]), 1e-12))))

    def off(th: float) -> float:
        return abs((q[0] - th + math.pi) % (2 * math.pi) - math.pi)

    s1 = off(psi + phi + math.pi / 2) <= off(psi - phi + math.pi / 2)
    s5 = (q[4] + math.pi) % (2 * math.pi) - math.pi >= 0.0
    s3 = (q[2] + math.pi) % (2 * math.pi) - math.pi >= 0.0
    return 4 * (not s1) + 2 * (not s5) + (not s3)
