"""Kinematics of the UR5e: DH forward kinematics and the general closed-form inverse kinematics.

* Forward kinematics with the UR5e's Denavit-Hartenberg parameters measured from the Menagerie
  model (its joint zeros equal the DH zeros and ``attachment_site`` is the DH flange frame; a test
  checks this): in numpy (:func:`ur5e_fk`, :func:`ur5e_frames`) and compiled for the collision
  check (:func:`dh_frames`).
* The closed-form inverse kinematics of the UR arms after K. P. Hawkins, *Analytic Inverse
  Kinematics for the Universal Robots UR-5/UR-10 Arms*, Georgia Tech, 2013, for any flange pose:
  all eight solution branches of every waypoint are computed at once (:func:`ur5e_ik_all`); the
  executed branch is the one closest to the start configuration, unwrapped along the path so that
  it stays continuous (:func:`select_branch`, :func:`ur5e_ik_path`, :func:`branch_of`).

The same closed form for a gripper pointing straight down, the online path's, is in
:mod:`dmptamp.sim.topdown`; the sweep bounds the collision check advances by in
:mod:`dmptamp.sim.sweep`. The IK solver registry (:data:`~dmptamp.sim.IK_SOLVERS`: this closed
form and mink's differential IK for arms without one) is :mod:`dmptamp.sim.ik`.

Notation: ``T06`` is the flange pose in the arm's base frame (4x4); ``qs`` joint trajectories of
shape (n, 6) [rad]; a *branch* is one of the 8 sign choices (shoulder, wrist, elbow).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

# UR5e DH parameters as the Menagerie MJCF encodes them (body offsets of ur5e.xml) [m].
UR5E_D = np.array([0.163, 0.0, 0.0, 0.134, 0.1, 0.1])
UR5E_A = np.array([0.0, -0.425, -0.392, 0.0, 0.0, 0.0])
UR5E_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

# The 8 branches as signs (shoulder, wrist, elbow), in a fixed order.
BRANCH_SIGNS = np.array(
    [(s1, s5, s3) for s1 in (1.0, -1.0) for s5 in (1.0, -1.0) for s3 in (1.0, -1.0)]
)
#: :data:`BRANCH_SIGNS` as a contiguous array for the compiled kernels.
BRANCH_SIGNS_NB = np.ascontiguousarray(BRANCH_SIGNS, dtype=float)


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
    signs = BRANCH_SIGNS if branches is None else BRANCH_SIGNS[branches]
    T = np.ascontiguousarray(T06, dtype=float)
    return _ik_kernel(T, np.ascontiguousarray(signs, dtype=float))


@numba.njit(cache=True)
def _ik_kernel(
    T06: np.ndarray, signs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled (tests call it through numba)
    """:func:`ur5e_ik_all` as loops (numba): per target and branch (signs s1, s5, s3)."""
    d1, d4, d5, d6 = UR5E_D[0], UR5E_D[3], UR5E_D[4], UR5E_D[5]
    a2, a3 = UR5E_A[1], UR5E_A[2]
    n, nb = T06.shape[0], signs.shape[0]
    qs = np.empty((n, nb, 6))
    ok = np.ones((n, nb), dtype=np.bool_)
    pi, two_pi = math.pi, 2.0 * math.pi
    for i in range(n):
        R = T06[i]
        px, py, pz = R[0, 3], R[1, 3], R[2, 3]
        # θ1 from the wrist centre p05 (Hawkins eq. for the shoulder)
        p05x, p05y, p05z = px - d6 * R[0, 2], py - d6 * R[1, 2], pz - d6 * R[2, 2]
        ratio = d4 / max(math.hypot(p05x, p05y), 1e-12)
        reach_ok = abs(ratio) <= 1.0
        phi = math.acos(min(max(ratio, -1.0), 1.0))
        psi = math.atan2(p05y, p05x)
        for k in range(nb):
            s1, s5, s3 = signs[k, 0], signs[k, 1], signs[k, 2]
            th1 = psi + s1 * phi + pi / 2
            c1, sn1 = math.cos(th1), math.sin(th1)
            # θ5 from the flange position projected on the shoulder's normal
            arg5 = (px * sn1 - py * c1 - d4) / d6
            good = reach_ok and abs(arg5) <= 1.0
            th5 = s5 * math.acos(min(max(arg5, -1.0), 1.0))
            sn5, cn5 = math.sin(th5), math.cos(th5)
            good = good and abs(sn5) > 1e-6
            sn5s = sn5 if abs(sn5) > 1e-6 else 1e-6
            # θ6 from the base axes seen from the flange
            th6 = math.atan2(
                (-R[0, 1] * sn1 + R[1, 1] * c1) / sn5s, (R[0, 0] * sn1 - R[1, 0] * c1) / sn5s
            )
            c6, sn6 = math.cos(th6), math.sin(th6)
            # planar 3R problem in frame 1 from the flange axes x6, y6, z6 (columns of R):
            # x5 = c6 x6 - s6 y6, y5 = s6 x6 + c6 y6, x4 = c5 x5 - s5 z6, o4 = p05 + d5 y5
            x5 = (c6 * R[0, 0] - sn6 * R[0, 1], c6 * R[1, 0] - sn6 * R[1, 1],
                  c6 * R[2, 0] - sn6 * R[2, 1])  # fmt: skip
            y5 = (sn6 * R[0, 0] + c6 * R[0, 1], sn6 * R[1, 0] + c6 * R[1, 1],
                  sn6 * R[2, 0] + c6 * R[2, 1])  # fmt: skip
            x4x = cn5 * x5[0] - sn5 * R[0, 2]
            x4y = cn5 * x5[1] - sn5 * R[1, 2]
            x4z = cn5 * x5[2] - sn5 * R[2, 2]
            o4x, o4y, o4z = p05x + d5 * y5[0], p05y + d5 * y5[1], p05z + d5 * y5[2]
            p14x = c1 * o4x + sn1 * o4y
            p14y = o4z - d1
            arg3 = (p14x * p14x + p14y * p14y - a2 * a2 - a3 * a3) / (2 * a2 * a3)
            good = good and abs(arg3) <= 1.0
            th3 = s3 * math.acos(min(max(arg3, -1.0), 1.0))
            th2 = math.atan2(p14y, p14x) - math.atan2(a3 * math.sin(th3), a2 + a3 * math.cos(th3))
            # T14's rotation is Rz(θ2 + θ3 + θ4) Rx(α4): its first column gives the sum
            th4 = math.atan2(x4z, c1 * x4x + sn1 * x4y) - th2 - th3
            for j, th in enumerate((th1, th2, th3, th4, th5, th6)):
                qs[i, k, j] = (th + pi) % two_pi - pi  # wrap to [-π, π)
            ok[i, k] = good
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
    lo = np.ascontiguousarray(limits[:, 0], dtype=float)
    hi = np.ascontiguousarray(limits[:, 1], dtype=float)
    un, b, i_failed = _select_kernel(
        np.ascontiguousarray(qs_all, dtype=float),
        np.ascontiguousarray(ok, dtype=np.bool_),
        np.ascontiguousarray(q_start, dtype=float),
        lo,
        hi,
        float(max_step),
    )
    if b < 0:
        return None, i_failed, f"no continuous IK branch beyond waypoint {i_failed}"
    return un[:, b, :], None, ""


@numba.njit(cache=True, error_model="numpy")
def _select_kernel(
    qs_all: np.ndarray,
    ok: np.ndarray,
    q_start: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_step: float,
) -> tuple[np.ndarray, int, int]:  # pragma: no cover - compiled (tests call it through numba)
    """:func:`select_branch` as loops (numba): the unwrapped branches, the chosen one (-1 if
    none) and, on failure, the furthest waypoint any branch reaches."""
    n, nb = qs_all.shape[0], qs_all.shape[1]
    two_pi = 2.0 * math.pi
    un = np.empty_like(qs_all)
    best, best_dist = -1, np.inf
    i_failed = 0
    for b in range(nb):
        feasible = True
        step_fail = n  # first waypoint whose step from the previous one is too large
        for j in range(6):
            # unwrap (as np.unwrap: each step by the whole turns that bring it into [-π, π]),
            # starting by the whole turns nearest q_start
            un[0, b, j] = qs_all[0, b, j] + two_pi * np.rint(
                (q_start[j] - qs_all[0, b, j]) / two_pi
            )
            mn = mx = un[0, b, j]
            for i in range(1, n):
                dq = qs_all[i, b, j] - qs_all[i - 1, b, j]
                step = dq - two_pi * np.rint(dq / two_pi)
                un[i, b, j] = un[i - 1, b, j] + step
                mn, mx = min(mn, un[i, b, j]), max(mx, un[i, b, j])
                if abs(step) > max_step:
                    step_fail = min(step_fail, i)
            # shift by one turn if that brings the whole branch inside the joint's limits
            if mn < lo[j] or mx > hi[j]:
                for shift in (two_pi, -two_pi):
                    if mn + shift >= lo[j] and mx + shift <= hi[j]:
                        for i in range(n):
                            un[i, b, j] += shift
                        mn, mx = mn + shift, mx + shift
                        break
            if mn < lo[j] or mx > hi[j]:
                feasible = False
        reach = n  # first waypoint of this branch that is missing, out of limits or a jump
        for i in range(n):
            good = ok[i, b] and i < step_fail
            for j in range(6):
                good = good and lo[j] <= un[i, b, j] <= hi[j]
            if not good:
                reach = i
                break
        if reach < n:
            feasible = False
        if feasible:
            dist = 0.0
            for j in range(6):
                dist += (un[0, b, j] - q_start[j]) ** 2
            if dist < best_dist:
                best, best_dist = b, dist
        else:
            i_failed = max(i_failed, reach if reach < n else 0)
    return un, best, i_failed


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


# -- compiled forward kinematics ------------------------------------------------------------------

# cos and sin of the UR5e's DH twists α (π/2, 0, 0, π/2, -π/2, 0), exact
_CA = (0.0, 1.0, 1.0, 0.0, 0.0, 1.0)
_SA = (1.0, 0.0, 0.0, 1.0, -1.0, 0.0)


@numba.njit(cache=True, error_model="numpy")
def dh_frames(q: np.ndarray, base: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """The DH frames 0..6 of the UR5e at joints ``q`` (6,) in the world, written to ``out``.

    The same transforms as :func:`ur5e_frames` (with the twists' cosines and sines exact),
    after the arm base's pose ``base`` (12,: rotation row-major, then translation). Frame k is
    rigid with link k (frame 6 is the flange), so a geom of link k keeps one pose in frame k.

    Args:
        q: Joints, shape (6,) [rad].
        base: The base frame in the world, shape (12,).
        out: Frames, shape (7, 12): rotation row-major (9), then the origin (3) [m].
    """
    out[0, :] = base
    for k in range(6):
        c, s = math.cos(q[k]), math.sin(q[k])
        ca, sa, a, d = _CA[k], _SA[k], UR5E_A[k], UR5E_D[k]
        # DH columns: (c, s, 0), (-s ca, c ca, sa), (s sa, -c sa, ca); origin (a c, a s, d)
        for r in range(3):
            p0, p1, p2 = out[k, 3 * r], out[k, 3 * r + 1], out[k, 3 * r + 2]
            out[k + 1, 3 * r] = p0 * c + p1 * s
            out[k + 1, 3 * r + 1] = -p0 * s * ca + p1 * c * ca + p2 * sa
            out[k + 1, 3 * r + 2] = p0 * s * sa - p1 * c * sa + p2 * ca
            out[k + 1, 9 + r] = p0 * a * c + p1 * a * s + p2 * d + out[k, 9 + r]
