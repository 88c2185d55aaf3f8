"""One movement's compiled path: shape → Cartesian path → IK → sweep bounds → validation.

The executive turns an action's movement into a joint path by trying shapes in order until one
is valid (design.md §8). Here that whole loop is one compiled call (numba) with no Python
between its stages: for each shape (r_c, r_L) in turn,

1. the shape policy's network and calibration give the forcing weights θ(r_c, r_L), and the
   DMP's fixed linear map rolls them out from the start to the goal with roto-dilatation and the
   height shear (a compiled mirror of ``ShapePolicy.predict`` and
   ``ShapePolicy.rollout_positions`` on the arrays ``ShapePolicy.inference_arrays()`` gives;
   ``tests/tamp/test_movement_path.py`` checks that they agree), or a straight minimum-jerk
   line;
2. the top-down closed-form IK solves it on one continuous branch and gives its sweep bounds in
   the same pass (:func:`~dmptamp.sim.topdown.topdown_path_steps`);
3. the swept check validates it (:mod:`dmptamp.sim._check_paths`), the context (cube poses,
   held cube, allowed contacts) applied once for the movement;

and the first valid shape ends the loop. Each stage's time is taken inside the call on the clock
of ``time.perf_counter`` (``clock_gettime(CLOCK_MONOTONIC)``), so the executive records it per
stage as before. A caller whose shapes come from elsewhere passes the Cartesian paths instead
(stage 1 skipped).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np

from dmptamp.sim import _check_context as cc
from dmptamp.sim import _check_kernels as ck
from dmptamp.sim import _check_paths as cp
from dmptamp.sim._native import floats_at, ints_at, now
from dmptamp.sim.topdown import topdown_path_steps

if TYPE_CHECKING:
    from dmptamp.policy.shape_policy import InferenceArrays

ACTIVATIONS = ("tanh", "relu", "logistic", "identity")

#: Waypoints of the straight minimum-jerk line (the executive's ``min_jerk_line``).
LINE_STEPS = 200

# -- the shape model's flat layout (``pack_model``) --
M_NB, M_NSTEPS, M_NHIDDEN, M_ACT, M_CALIBRATE, M_NRL, M_OFFSETS = 0, 1, 2, 3, 4, 5, 6
(
    O_HW, O_HB, O_OW, O_OB, O_XBASE, O_PGT, O_PG, O_PBLOCK, O_SHIFT, O_RL, O_CHK, O_POS, O_LAT,
    O_MISC, N_OFFSETS,
) = range(15)  # fmt: skip
# misc floats: demo length, demo start (3), demo goal (3), the trained r_c range (2)
N_MISC = 9

# -- the movement table (``ground_entry``; the world fills it, :class:`dmptamp.sim.World`) --
(
    G_CHECKER, G_MODEL_F, G_NMODEL_F, G_MODEL_I, G_NMODEL_I, G_SHAPES, G_NSHAPES_CAP, G_OUTCOME,
    G_TIMES, G_CONSTS, G_P_QPOS, G_NQ, G_P_XPOS, G_P_XMAT, G_NBODY, G_BASE_BODY, G_CUBE_BODY,
    G_NCUBES, G_CENTRES, G_NCELLS, G_PATHS, G_NPATHS, G_PATH_LEN, N_GROUND,
) = range(24)  # fmt: skip
# the table's float constants: joint limits (6 + 6), the largest IK step, the links' extents
# (5, the whole-robot sweep bound's), the TCP in the flange frame (3), the arm base's position (3)
K_LO, K_HI, K_MAX_STEP, K_EXTENT, K_TCP, K_BASE_P, N_CONSTS = 0, 6, 12, 13, 18, 21, 24

# outcome per shape: (status, step, hit1, hit2); status codes
S_UNTRIED, S_SUCCESS, S_IK_FAILED, S_COLLISION = -1, 0, 1, 2
# what ground_entry returns besides the path: the chosen shape, or
E_NONE, E_BAD_RC, E_BAD_RL = -1, -2, -3
# stage seconds out: policy, rollout, ik, validate, then the number of checked configurations and
# the seconds of the validation's set-up (its context: part of validate)
T_POLICY, T_ROLLOUT, T_IK, T_VALIDATE, T_CHECKED, T_CONTEXT, T_CHOSEN, N_TIMES = range(8)


class PackedModel(NamedTuple):
    """A shape model as one float and one int array (:func:`pack_model`)."""

    floats: np.ndarray
    ints: np.ndarray
    n_steps: int
    trained_rl: np.ndarray
    rc_range: tuple[float, float]


def pack_model(arrays: InferenceArrays) -> PackedModel:
    """Flatten ``ShapePolicy.inference_arrays()`` for the kernel.

    Raises:
        ValueError: For an activation the kernel does not know.
    """
    if arrays.activation not in ACTIVATIONS:
        raise ValueError(f"activation {arrays.activation!r}; the kernel knows {ACTIVATIONS}")
    nb = arrays.lateral.shape[0]
    parts = [
        arrays.hidden_w, arrays.hidden_b, arrays.out_w, arrays.out_b, arrays.x_base,
        arrays.proj_gt, arrays.proj_g, arrays.proj_block, arrays.shift, arrays.trained_rl,
        arrays.checkpoints, arrays.position_map, arrays.lateral,
        np.r_[arrays.demo_length, arrays.demo_start, arrays.demo_goal, arrays.rc_range],
    ]  # fmt: skip
    offsets = np.cumsum([0] + [p.size for p in parts])
    floats = np.ascontiguousarray(np.concatenate([np.ravel(p) for p in parts]), dtype=float)
    ints = np.zeros(M_OFFSETS + len(offsets), dtype=np.int64)
    ints[M_NB] = nb
    ints[M_NSTEPS] = arrays.position_map.shape[0]
    ints[M_NHIDDEN] = arrays.hidden_b.shape[0]
    ints[M_ACT] = ACTIVATIONS.index(arrays.activation)
    ints[M_CALIBRATE] = bool(arrays.calibrate)
    ints[M_NRL] = arrays.trained_rl.shape[0]
    ints[M_OFFSETS:] = offsets
    lo, hi = (float(x) for x in arrays.rc_range)
    return PackedModel(floats, ints, int(ints[M_NSTEPS]), np.array(arrays.trained_rl), (lo, hi))


@numba.njit(cache=True, error_model="numpy")
def _part(mf: np.ndarray, mi: np.ndarray, i: int) -> np.ndarray:  # pragma: no cover
    return mf[mi[M_OFFSETS + i] : mi[M_OFFSETS + i + 1]]


@numba.njit(cache=True, error_model="numpy")
def predict(mf: np.ndarray, mi: np.ndarray, rc: float, rl: float) -> np.ndarray:  # pragma: no cover
    """``ShapePolicy.predict(rc, rl)``: the network, then the calibration, shape (2 n_basis,)."""
    nb, n, nh = mi[M_NB], mi[M_NSTEPS], mi[M_NHIDDEN]
    hw = _part(mf, mi, O_HW).reshape((2, nh))
    hb = _part(mf, mi, O_HB)
    ow = _part(mf, mi, O_OW).reshape((nh, 2 * nb))
    ob = _part(mf, mi, O_OB)
    act = mi[M_ACT]
    theta = ob.copy()
    for j in range(nh):
        a = rc * hw[0, j] + rl * hw[1, j] + hb[j]
        if act == 0:
            h = math.tanh(a)
        elif act == 1:
            h = max(a, 0.0)
        elif act == 2:
            h = 1.0 / (1.0 + math.exp(-a))
        else:
            h = a
        for o in range(2 * nb):
            theta[o] += h * ow[j, o]
    if not mi[M_CALIBRATE]:
        return theta
    # ShapePolicy._calibrated: the goal closure, then the height scaled to r_c exactly
    length = _part(mf, mi, O_MISC)[0]
    x_base = _part(mf, mi, O_XBASE)
    pgt = _part(mf, mi, O_PGT).reshape((nb, n))
    pg = _part(mf, mi, O_PG).reshape((n, nb))
    trained = _part(mf, mi, O_RL)
    chk = _part(mf, mi, O_CHK).reshape((mi[M_NRL], 2))
    c1, c2 = np.nan, np.nan
    for i in range(trained.shape[0]):
        if trained[i] == rl:
            c1, c2 = chk[i, 0], chk[i, 1]
    if math.isnan(c1):  # between trained values: the continuous extension of the checkpoints
        c1, c2 = (11.0 - 10.0 * rl) / 21.0 * length, (10.0 + 10.0 * rl) / 21.0 * length
    i1, i2, d1, d2 = 0, 0, np.inf, np.inf
    for t in range(n):
        x = x_base[t]
        for b in range(nb):
            x += theta[b] * pgt[b, t]
        if abs(x - c1) < d1:
            i1, d1 = t, abs(x - c1)
        if abs(x - c2) < d2:
            i2, d2 = t, abs(x - c2)
    h1, h2 = 0.0, 0.0
    for b in range(nb):
        h1 += pg[i1, b] * theta[nb + b]
        h2 += pg[i2, b] * theta[nb + b]
    height = min(h1, h2)
    block = _part(mf, mi, O_PBLOCK).reshape((2 * nb, 2 * nb))
    shift = _part(mf, mi, O_SHIFT)
    out = shift.copy()
    for o in range(2 * nb):
        for b in range(2 * nb):
            out[o] += block[o, b] * theta[b]
    target = rc * length
    if height > 0.02 * length and target > 0.02 * length and 0.5 < target / height < 2.0:
        for b in range(nb, 2 * nb):
            out[b] *= target / height
    return out


@numba.njit(cache=True, error_model="numpy")
def rollout(
    mf: np.ndarray, mi: np.ndarray, theta: np.ndarray, start: np.ndarray, goal: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """``ShapePolicy.rollout_positions(..., theta=theta)``: the DMP's positions from ``start`` to
    ``goal`` at the start's height, roto-dilated, then sheared onto the goal, shape (n, 3) [m]."""
    nb, n = mi[M_NB], mi[M_NSTEPS]
    pos = _part(mf, mi, O_POS).reshape((n, nb + 2))
    lat = _part(mf, mi, O_LAT)
    misc = _part(mf, mi, O_MISC)
    # roto_dilatation(start, goal, demo_start, demo_goal)
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    l_new, a_new = math.hypot(dx, dy), math.atan2(dy, dx)
    ddx, ddy = misc[4] - misc[1], misc[5] - misc[2]
    l_demo, a_demo = math.hypot(ddx, ddy), math.atan2(ddy, ddx)
    scale = l_new / l_demo
    angle = a_new - a_demo
    c, s = math.cos(angle), math.sin(angle)
    m00, m01, m10, m11, m22 = c * scale, -s * scale, s * scale, c * scale, scale
    # coefficients [y0; g; θ Mᵀ] with θ's rows (X, lateral, Z)
    coef = np.empty((nb + 2, 3))
    coef[0, 0], coef[0, 1], coef[0, 2] = start[0], start[1], start[2]
    coef[1, 0], coef[1, 1], coef[1, 2] = goal[0], goal[1], start[2]
    for b in range(nb):
        wx, wy, wz = theta[b], lat[b], theta[nb + b]
        coef[2 + b, 0] = m00 * wx + m01 * wy
        coef[2 + b, 1] = m10 * wx + m11 * wy
        coef[2 + b, 2] = m22 * wz
    ys = np.zeros((n, 3))
    for t in range(n):
        for j in range(nb + 2):
            p = pos[t, j]
            ys[t, 0] += p * coef[j, 0]
            ys[t, 1] += p * coef[j, 1]
            ys[t, 2] += p * coef[j, 2]
    dz = goal[2] - start[2]
    if dz != 0.0:  # shear_positions
        ex, ey, k = dx / l_new, dy / l_new, dz / l_new
        for t in range(n):
            ys[t, 2] += k * ((ys[t, 0] - start[0]) * ex + (ys[t, 1] - start[1]) * ey)
    return ys


@numba.njit(cache=True, error_model="numpy")
def line(start: np.ndarray, goal: np.ndarray, n: int) -> np.ndarray:  # pragma: no cover
    """The straight minimum-jerk line (Flash & Hogan 1985), shape (n, 3) [m]."""
    out = np.empty((n, 3))
    for t in range(n):
        sig = t / (n - 1)
        blend = 10 * sig**3 - 15 * sig**4 + 6 * sig**5
        for a in range(3):
            out[t, a] = start[a] + blend * (goal[a] - start[a])
    return out


@numba.njit(cache=True, error_model="numpy")
def ground_entry(
    gt: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    q_start: np.ndarray,
    yaw0: float,
    yaw1: float,
    rc: float,
    rl: float,
    n_shapes: int,
    check: bool,
    held: int,
    pick: int,
    released: int,
    cell: int,
    lift: np.ndarray,
) -> tuple[np.ndarray, int, int, float, float, float, float]:  # pragma: no cover - compiled
    """Try a movement's shapes in order until one is valid.

    Args:
        gt: The movement table (``G_*``): the checker's address table, the shape model, the
            buffers below, the physics state, the scene.
        start: The TCP's start, shape (3,) [m].
        goal: Its goal, shape (3,) [m].
        q_start: The IK branch's reference, shape (6,) [rad].
        yaw0: The yaw at the start [rad].
        yaw1: The yaw at the goal [rad].
        rc: With ``n_shapes`` = 1, the shape's r_c (NaN: the straight line).
        rl: ... its r_L.
        n_shapes: How many shapes: 1 for (rc, rl); k > 1 for the table's shape buffer (k, 2);
            0 for the table's Cartesian paths.
        check: Validate (else IK only).
        held: The held cube's index, or -1.
        pick: The pick target's index, or -1.
        released: The cube just released, or -1.
        cell: The target cell's index, or -1.
        lift: Where the held cube was lifted from, XY (2,) [m] (NaN: where it is at the start).

    Returns:
        ``(qs, chosen, n_checked, policy_s, rollout_s, ik_s, validate_s)``: the joint path of the
        first valid shape (n, 6), empty if none; its index (``E_*`` codes for none or a shape
        outside the model); the configurations checked; the stage seconds. The outcome of every
        shape tried goes to the table's outcome buffer (status, step, hit pair), the stage
        seconds also to its times buffer (with the context's own).
    """
    times = floats_at(gt[G_TIMES], N_TIMES)
    times[:] = 0.0
    times[T_CHOSEN] = E_NONE
    if n_shapes == 1:
        shapes = np.empty((1, 2))
        shapes[0, 0], shapes[0, 1] = rc, rl
    elif n_shapes > 1:
        shapes = floats_at(gt[G_SHAPES], 2 * n_shapes).reshape((n_shapes, 2))
    else:
        shapes = np.full((gt[G_NPATHS], 2), np.nan)
    mf = floats_at(gt[G_MODEL_F], gt[G_NMODEL_F])
    mi = ints_at(gt[G_MODEL_I], gt[G_NMODEL_I])
    bad = _bad_shapes(shapes, mf, mi, gt[G_NMODEL_F] > 1)
    if bad < 0:
        times[T_CHOSEN] = bad
        return np.empty((0, 6)), bad, 0, 0.0, 0.0, 0.0, 0.0
    consts = floats_at(gt[G_CONSTS], N_CONSTS)
    outcome = ints_at(gt[G_OUTCOME], 4 * shapes.shape[0]).reshape((shapes.shape[0], 4))
    tab = ints_at(gt[G_CHECKER], ck.N_TABLE)
    req = np.zeros(cc.N_REQUEST, dtype=np.int64)
    req_f = np.zeros(cc.N_REQUEST_F)
    req[cc.Q_HELD], req[cc.Q_PICK], req[cc.Q_RELEASED] = held, pick, released
    has_lift = not math.isnan(lift[0])
    req[cc.Q_LIFT] = held >= 0 and has_lift
    req[cc.Q_LIFT_AT_START] = held >= 0 and not has_lift
    req_f[cc.R_LIFT], req_f[cc.R_LIFT + 1] = lift[0], lift[1]
    if cell >= 0:
        centres = floats_at(gt[G_CENTRES], 2 * gt[G_NCELLS]).reshape((gt[G_NCELLS], 2))
        req[cc.Q_CELL] = 1
        req_f[cc.R_CELL], req_f[cc.R_CELL + 1] = centres[cell, 0], centres[cell, 1]
    paths = floats_at(gt[G_PATHS], 3 * gt[G_NPATHS] * gt[G_PATH_LEN]).reshape(
        (gt[G_NPATHS], gt[G_PATH_LEN], 3)
    )
    chosen, qs = _ground(
        tab, gt, consts, shapes, mf, mi, paths, n_shapes == 0, start, goal, q_start, yaw0, yaw1,
        check, req, req_f, outcome, times,
    )  # fmt: skip
    times[T_CHOSEN] = chosen
    return (
        qs, chosen, int(times[T_CHECKED]), times[T_POLICY], times[T_ROLLOUT], times[T_IK],
        times[T_VALIDATE],
    )  # fmt: skip


@numba.njit(cache=True, error_model="numpy")
def _bad_shapes(
    shapes: np.ndarray, mf: np.ndarray, mi: np.ndarray, has_model: bool
) -> int:  # pragma: no cover - compiled
    """0 if every shape is the straight line or one the model was trained for, else the
    ``E_*`` code of the first that is not."""
    for i in range(shapes.shape[0]):
        rc, rl = shapes[i, 0], shapes[i, 1]
        if math.isnan(rc):
            continue
        if not has_model:
            return E_BAD_RC
        misc = _part(mf, mi, O_MISC)
        if not (misc[7] <= rc <= misc[8]):
            return E_BAD_RC
        trained = _part(mf, mi, O_RL)
        if not np.any(np.abs(trained - rl) < 1e-9):
            return E_BAD_RL
    return 0


@numba.njit(cache=True, error_model="numpy")
def _turned(q0: np.ndarray, q_start: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether a path's first waypoint has a joint a whole turn from ``q_start`` (the IK's
    rule shifts a branch by a turn to fit the joint limits)."""
    for j in range(6):
        if abs(q0[j] - q_start[j]) > math.pi:
            return True
    return False


@numba.njit(cache=True, error_model="numpy")
def _ground(
    tab: np.ndarray,
    gt: np.ndarray,
    consts: np.ndarray,
    shapes: np.ndarray,
    mf: np.ndarray,
    mi: np.ndarray,
    paths: np.ndarray,
    use_paths: bool,
    start: np.ndarray,
    goal: np.ndarray,
    q_start: np.ndarray,
    yaw0: float,
    yaw1: float,
    check: bool,
    req: np.ndarray,
    req_f: np.ndarray,
    outcome: np.ndarray,
    times: np.ndarray,
) -> tuple[int, np.ndarray]:  # pragma: no cover - compiled
    """The shape loop of :func:`ground_entry`: the chosen shape (-1 for none) and its path."""
    lo, hi = consts[K_LO : K_LO + 6], consts[K_HI : K_HI + 6]
    tcp = consts[K_TCP : K_TCP + 3]
    base_p = consts[K_BASE_P : K_BASE_P + 3]
    prepared = False
    for i in range(shapes.shape[0]):
        outcome[i, 0], outcome[i, 1], outcome[i, 2], outcome[i, 3] = S_UNTRIED, -1, -1, -1
    for i in range(shapes.shape[0]):
        t0 = now()
        if use_paths:
            ys = paths[i].copy()
            t1 = t0
        elif math.isnan(shapes[i, 0]):
            ys = line(start, goal, LINE_STEPS)
            t1 = t0
        else:
            theta = predict(mf, mi, shapes[i, 0], shapes[i, 1])
            t1 = now()
            ys = rollout(mf, mi, theta, start, goal)
        t2 = now()
        qs, steps, i_failed = topdown_path_steps(
            ys, yaw0, yaw1, tcp, base_p, q_start, lo, hi, consts[K_MAX_STEP],
            consts[K_EXTENT : K_EXTENT + 5],
        )  # fmt: skip
        t3 = now()
        times[T_POLICY] += t1 - t0
        times[T_ROLLOUT] += t2 - t1
        times[T_IK] += t3 - t2
        if i_failed >= 0 or qs.shape[0] == 0:
            outcome[i, 0], outcome[i, 1] = S_IK_FAILED, i_failed
            continue
        if _turned(qs[0], q_start):
            # inside the limits only if a joint starts a whole turn from where it is: no path
            # from here (the arm would have to turn that joint first)
            outcome[i, 0], outcome[i, 1] = S_IK_FAILED, 0
            continue
        if not check:
            outcome[i, 0] = S_SUCCESS
            return i, qs
        if not prepared:
            _apply(tab, gt, req, req_f, qs[0])
            prepared = True
            times[T_CONTEXT] += now() - t3
        s = ck.scene_of(tab)
        cum_f, cum_a = cp.step_cums(s, steps)
        h1, h2, hit_i, n_checked = cp.validate_path(s, qs, cum_f, cum_a)
        times[T_VALIDATE] += now() - t3
        times[T_CHECKED] += n_checked
        if h1 >= 0:
            outcome[i, 0], outcome[i, 1], outcome[i, 2], outcome[i, 3] = S_COLLISION, hit_i, h1, h2
            continue
        outcome[i, 0] = S_SUCCESS
        return i, qs
    return -1, np.empty((0, 6))


@numba.njit(cache=True, error_model="numpy")
def _apply(
    tab: np.ndarray, gt: np.ndarray, req: np.ndarray, req_f: np.ndarray, q0: np.ndarray
) -> None:  # pragma: no cover - compiled
    """The movement's check context from the physics state (the held cube's pose in the gripper
    base as the physics has it now), the arm at ``q0``."""
    held = req[cc.Q_HELD]
    if held >= 0:
        nb = gt[G_NBODY]
        p_xpos = floats_at(gt[G_P_XPOS], 3 * nb).reshape((nb, 3))
        p_xmat = floats_at(gt[G_P_XMAT], 9 * nb).reshape((nb, 9))
        body = ints_at(gt[G_CUBE_BODY], gt[G_NCUBES])[held]
        cc.held_in_base(p_xpos, p_xmat, body, gt[G_BASE_BODY], req_f)
    cc.prepare(tab, req, req_f, floats_at(gt[G_P_QPOS], gt[G_NQ]), q0)
