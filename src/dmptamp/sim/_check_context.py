"""The collision checker's compiled context set-up and entries (private to :mod:`dmptamp.sim`).

A context (the held cube, the pick target, the allowed-contact zones;
:class:`dmptamp.sim.validation.CheckContext`) is applied once per movement: :func:`prepare` sets
the held-cube proxy in the checker model, runs the scene's kinematics once and fills the
workspace the kernels of :mod:`dmptamp.sim._check_kernels` read
(:class:`~dmptamp.sim._check_kernels.Scene`), from the checker's static set-up (:class:`Setup`,
entries 11.. of the address table). The entries called from Python take the address table and
the call's own arguments.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from dmptamp.sim._check_kernels import (
    E_GRIP_DEPTH,
    ENV_F,
    F_BASE,
    F_CELL,
    F_CUBES_TOP,
    F_ENV_TOP,
    F_EXT,
    F_HEADER,
    F_LIFT,
    F_PICK,
    F_RELEASED,
    F_RHO,
    F_SAFETY,
    F_TABLE_TOP,
    F_TCP,
    F_ZONE_HALF,
    I_HAS_CELL,
    I_HAS_LIFT,
    I_HEADER,
    I_NENV,
    I_NROWS,
    I_PICK_COL,
    I_PROXY,
    I_PROXY_ROW,
    I_RELEASED_COL,
    I_SLIDE,
    I_SLIDE_GRIP,
    I_TABLE,
    MAX_ROWS,
    PICK_ZONE,
    ROW_F,
    SLIDE,
    T_D,
    T_M,
    T_NGEOM,
    T_NWS_F,
    T_NWS_I,
    T_WS_F,
    T_WS_I,
    T_XMAT,
    T_XPOS,
    _mj_geom_distance,
    _mj_kinematics,
    _mju_mat2quat,
    check_config,
    config_clearance,
    grasp_zone_left,
    pose_rows,
    scene_of,
    write_pose,
)
from dmptamp.sim._check_paths import path_cums, validate_path
from dmptamp.sim._native import floats_at, ints_at
from dmptamp.sim.kinematics import dh_frames
from dmptamp.sim.sweep import joint_trig


class Setup(NamedTuple):
    """What :func:`prepare` reads besides the workspace: the checker's static set-up, views of
    the checker's model and data, and the physics state (views by address, ``setup_of``)."""

    tpl_i: np.ndarray  # (2, 3, MAX_ROWS) ids, links, flange flags per holding state
    tpl_f: np.ndarray  # (2, MAX_ROWS, ROW_F) rows per holding state (arm links' poses set)
    tpl_n: np.ndarray  # (2,) rows per holding state
    cube_geom: np.ndarray  # (n_cubes,) cube geom ids
    cube_body: np.ndarray  # (n_cubes,) cube body ids
    qadr: np.ndarray  # (6,) the arm's qpos addresses
    c_qpos: np.ndarray  # checker data qpos
    c_xpos: np.ndarray  # checker data body xpos (nbody, 3)
    m_pos: np.ndarray  # checker model geom_pos (ngeom, 3)
    m_quat: np.ndarray  # checker model geom_quat (ngeom, 4)
    m_size: np.ndarray  # checker model geom_size (ngeom, 3)
    m_rbound: np.ndarray  # checker model geom_rbound (ngeom,)
    m_aabb: np.ndarray  # checker model geom_aabb (ngeom, 6)
    consts: np.ndarray  # floats: table top, margin, zone half, base (12), TCP (3)
    ints: np.ndarray  # proxy geom, table geom, gripper base body, nq, n_cubes


# entries of the address table used by ``setup_of``
T_TPL_I, T_TPL_F, T_TPL_N, T_CUBE_GEOM, T_CUBE_BODY, T_QADR = 11, 12, 13, 14, 15, 16
T_C_QPOS, T_C_XPOS, T_M_POS, T_M_QUAT, T_M_SIZE, T_M_RBOUND, T_M_AABB = 17, 18, 19, 20, 21, 22, 23
T_CONSTS, T_INTS, T_NBODY, T_NQ, T_NCUBES = 24, 25, 26, 27, 28
# Setup.consts and Setup.ints
C_TABLE_TOP, C_MARGIN, C_ZONE_HALF, C_BASE, C_TCP, N_CONSTS = 0, 1, 2, 3, 15, 18
S_PROXY, S_TABLE, S_GRIPPER_BASE, N_INTS = 0, 1, 2, 3

# The request of a context (ints and floats; ``prepare``):
Q_HELD = 0  # the held cube's index in the scene's cube order, or -1
Q_PICK = 1  # the pick target's index, or -1
Q_RELEASED = 2  # the cube just released, or -1
Q_LIFT = 3  # 1: the held cube may touch the table in the square at (lift x, lift y)
Q_LIFT_AT_START = 4  # 1: ... in the square where it is at q0 (when no lift square is given)
Q_CELL = 5  # 1: the held cube may rest in the target cell at (cell x, cell y)
N_REQUEST = 6
# request floats: lift x, y; cell x, y; held position in the gripper base (3), quaternion (4)
R_LIFT, R_CELL, R_HELD_POS, R_HELD_QUAT, N_REQUEST_F = 0, 2, 4, 7, 11


@numba.njit(cache=True, error_model="numpy")
def setup_of(tab: np.ndarray) -> Setup:  # pragma: no cover - compiled
    """The :class:`Setup` the address table points at."""
    ng, nb, nq, nc = tab[T_NGEOM], tab[T_NBODY], tab[T_NQ], tab[T_NCUBES]
    return Setup(
        ints_at(tab[T_TPL_I], 2 * 3 * MAX_ROWS).reshape((2, 3, MAX_ROWS)),
        floats_at(tab[T_TPL_F], 2 * MAX_ROWS * ROW_F).reshape((2, MAX_ROWS, ROW_F)),
        ints_at(tab[T_TPL_N], 2),
        ints_at(tab[T_CUBE_GEOM], nc),
        ints_at(tab[T_CUBE_BODY], nc),
        ints_at(tab[T_QADR], 6),
        floats_at(tab[T_C_QPOS], nq),
        floats_at(tab[T_C_XPOS], 3 * nb).reshape((nb, 3)),
        floats_at(tab[T_M_POS], 3 * ng).reshape((ng, 3)),
        floats_at(tab[T_M_QUAT], 4 * ng).reshape((ng, 4)),
        floats_at(tab[T_M_SIZE], 3 * ng).reshape((ng, 3)),
        floats_at(tab[T_M_RBOUND], ng),
        floats_at(tab[T_M_AABB], 6 * ng).reshape((ng, 6)),
        floats_at(tab[T_CONSTS], N_CONSTS),
        ints_at(tab[T_INTS], N_INTS),
    )


@numba.njit(cache=True, error_model="numpy")
def held_in_base(
    p_xpos: np.ndarray, p_xmat: np.ndarray, cube_body: int, base_body: int, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """A held cube's pose in the gripper base from body poses (physics ``xpos``, ``xmat``):
    position (3) then quaternion (4) into ``out[4:11]`` (the request's floats)."""
    rel = np.empty(9)
    for a in range(3):
        for b in range(3):
            rel[3 * a + b] = (
                p_xmat[base_body, a] * p_xmat[cube_body, b]
                + p_xmat[base_body, 3 + a] * p_xmat[cube_body, 3 + b]
                + p_xmat[base_body, 6 + a] * p_xmat[cube_body, 6 + b]
            )
        out[R_HELD_POS + a] = (
            p_xmat[base_body, a] * (p_xpos[cube_body, 0] - p_xpos[base_body, 0])
            + p_xmat[base_body, 3 + a] * (p_xpos[cube_body, 1] - p_xpos[base_body, 1])
            + p_xmat[base_body, 6 + a] * (p_xpos[cube_body, 2] - p_xpos[base_body, 2])
        )
    quat = np.empty(4)
    _mju_mat2quat(quat.ctypes.data, rel.ctypes.data)
    out[R_HELD_QUAT : R_HELD_QUAT + 4] = quat


@numba.njit(cache=True, error_model="numpy")
def prepare(
    tab: np.ndarray, req: np.ndarray, req_f: np.ndarray, src_qpos: np.ndarray, q0: np.ndarray
) -> None:  # pragma: no cover - compiled
    """Apply a context: the held-cube proxy into the checker model, the scene's kinematics once
    (the physics ``src_qpos``, the arm at ``q0``), then the workspace: the robot rows (the
    flange-rigid geoms' poses in the flange frame as the fingers stand), the environment cubes,
    the scalars (the cubes' top, the zones, the flange bodies' extent), and the cubes the held
    cube and its gripper may slide along."""
    su = setup_of(tab)
    wf = floats_at(tab[T_WS_F], tab[T_NWS_F])
    wi = ints_at(tab[T_WS_I], tab[T_NWS_I])
    consts, ints = su.consts, su.ints
    held = req[Q_HELD]
    holding = 1 if held >= 0 else 0
    proxy, table = ints[S_PROXY], ints[S_TABLE]
    if holding:
        g = su.cube_geom[held]
        su.m_pos[proxy, :] = req_f[R_HELD_POS : R_HELD_POS + 3]
        su.m_quat[proxy, :] = req_f[R_HELD_QUAT : R_HELD_QUAT + 4]
        su.m_size[proxy, :] = su.m_size[g]
        size = su.m_size[g]
        su.m_rbound[proxy] = math.sqrt(size[0] ** 2 + size[1] ** 2 + size[2] ** 2)
        su.m_aabb[proxy, :3] = 0.0
        su.m_aabb[proxy, 3:] = size
    su.c_qpos[:] = src_qpos
    for j in range(6):
        su.c_qpos[su.qadr[j]] = q0[j]
    _mj_kinematics(tab[T_M], tab[T_D])
    # -- the rows
    n = su.tpl_n[holding]
    wi[I_NROWS] = n
    wi[I_PROXY] = proxy
    wi[I_TABLE] = table
    wi[I_PROXY_ROW] = -1
    i0 = I_HEADER
    r0 = F_HEADER
    for r in range(n):
        wi[i0 + r] = su.tpl_i[holding, 0, r]
        wi[i0 + MAX_ROWS + r] = su.tpl_i[holding, 1, r]
        wi[i0 + 2 * MAX_ROWS + r] = su.tpl_i[holding, 2, r]
        wf[r0 + r * ROW_F : r0 + (r + 1) * ROW_F] = su.tpl_f[holding, r]
        if su.tpl_i[holding, 0, r] == proxy:
            wi[I_PROXY_ROW] = r
    wf[F_TABLE_TOP] = consts[C_TABLE_TOP]
    wf[F_SAFETY] = consts[C_MARGIN]
    wf[F_ZONE_HALF] = consts[C_ZONE_HALF]
    wf[F_BASE : F_BASE + 12] = consts[C_BASE : C_BASE + 12]
    wf[F_TCP : F_TCP + 3] = consts[C_TCP : C_TCP + 3]
    # the checker data's geom poses of this pass, and the frames at q0
    ng = tab[T_NGEOM]
    c_gxpos = floats_at(tab[T_XPOS], 3 * ng).reshape((ng, 3))
    c_gxmat = floats_at(tab[T_XMAT], 9 * ng).reshape((ng, 9))
    frames = np.empty((7, 12))
    dh_frames(q0, wf[F_BASE : F_BASE + 12], frames)
    f6 = frames[6]
    # flange-rigid rows: pose in frame 6 (R6ᵀ (x - o6), R6ᵀ R), and their extent about the TCP
    tcp = np.empty(3)
    for a in range(3):
        tcp[a] = (
            f6[3 * a] * wf[F_TCP]
            + f6[3 * a + 1] * wf[F_TCP + 1]
            + f6[3 * a + 2] * wf[F_TCP + 2]
            + f6[9 + a]
        )
    rho, ext = 0.0, 0.0
    for r in range(n):
        if not wi[i0 + 2 * MAX_ROWS + r]:
            continue
        g = wi[i0 + r]
        row = wf[r0 + r * ROW_F : r0 + (r + 1) * ROW_F]
        for a in range(3):
            row[9 + a] = (
                f6[a] * (c_gxpos[g, 0] - f6[9]) + f6[3 + a] * (c_gxpos[g, 1] - f6[10])
                + f6[6 + a] * (c_gxpos[g, 2] - f6[11])
            )  # fmt: skip
            for b in range(3):
                row[3 * a + b] = (
                    f6[a] * c_gxmat[g, b] + f6[3 + a] * c_gxmat[g, 3 + b]
                    + f6[6 + a] * c_gxmat[g, 6 + b]
                )  # fmt: skip
        if g == proxy:
            row[12:15] = su.m_size[proxy]
            row[16] = su.m_rbound[proxy]
        rb = row[16]
        rx, ry, rz = c_gxpos[g, 0] - tcp[0], c_gxpos[g, 1] - tcp[1], c_gxpos[g, 2] - tcp[2]
        # the flange axis z6 = frame 6's third column
        along = rx * f6[2] + ry * f6[5] + rz * f6[8]
        dist_sq = rx * rx + ry * ry + rz * rz
        rho = max(rho, math.sqrt(max(dist_sq - along * along, 0.0)) + rb)
        ext = max(ext, math.sqrt(dist_sq) + rb)
    wf[F_RHO], wf[F_EXT] = rho, ext
    # -- the environment: every cube but the held one
    e0 = F_HEADER + MAX_ROWS * ROW_F
    k = 0
    top = -np.inf
    wi[I_PICK_COL], wi[I_RELEASED_COL] = -1, -1
    for i in range(su.cube_geom.shape[0]):
        if i == held:
            continue
        g = su.cube_geom[i]
        wi[i0 + 3 * MAX_ROWS + k] = g
        e = wf[e0 + k * ENV_F : e0 + (k + 1) * ENV_F]
        e[0:3] = c_gxpos[g]
        e[3:12] = c_gxmat[g]
        e[12:15] = su.m_size[g]
        e[15] = su.m_rbound[g]
        e[E_GRIP_DEPTH] = -SLIDE
        rise = abs(e[9]) * e[12] + abs(e[10]) * e[13] + abs(e[11]) * e[14]
        top = max(top, e[2] + rise)
        b = su.cube_body[i]
        if i == req[Q_PICK]:
            wi[I_PICK_COL] = k
            wf[F_PICK], wf[F_PICK + 1] = su.c_xpos[b, 0], su.c_xpos[b, 1]
        if i == req[Q_RELEASED]:
            wi[I_RELEASED_COL] = k
            wf[F_RELEASED], wf[F_RELEASED + 1] = su.c_xpos[b, 0], su.c_xpos[b, 1]
        k += 1
    wi[I_NENV] = k
    wf[F_CUBES_TOP] = top
    wf[F_ENV_TOP] = max(consts[C_TABLE_TOP], top)
    # -- the zones of the held cube
    wi[I_HAS_LIFT] = 0
    if holding and req[Q_LIFT]:
        wi[I_HAS_LIFT] = 1
        wf[F_LIFT], wf[F_LIFT + 1] = req_f[R_LIFT], req_f[R_LIFT + 1]
    elif holding and req[Q_LIFT_AT_START]:
        wi[I_HAS_LIFT] = 1
        wf[F_LIFT], wf[F_LIFT + 1] = c_gxpos[proxy, 0], c_gxpos[proxy, 1]
    wi[I_HAS_CELL] = req[Q_CELL]
    wf[F_CELL], wf[F_CELL + 1] = req_f[R_CELL], req_f[R_CELL + 1]
    # the cubes the held cube stands against (within the margin) in its lift square at q0: it
    # may slide up along them while in the square (check_config); and the cubes a geom of the
    # gripper stands against there, or with no cube held in the zone of the cube just released
    # (two touching cubes: the fingers around one stand at the other), which the gripper may
    # slide along alike
    wi[I_SLIDE], wi[I_SLIDE_GRIP] = 0, 0
    margin = consts[C_MARGIN]
    grip_zone = False
    if wi[I_HAS_LIFT]:
        off = max(abs(c_gxpos[proxy, 0] - wf[F_LIFT]), abs(c_gxpos[proxy, 1] - wf[F_LIFT + 1]))
        if off < wf[F_ZONE_HALF]:
            grip_zone = True
            for c in range(min(k, 63)):
                e = wi[i0 + 3 * MAX_ROWS + c]
                if _mj_geom_distance(tab[T_M], tab[T_D], proxy, e, margin, 0) < margin:
                    wi[I_SLIDE] |= 1 << c
    elif not holding and wi[I_RELEASED_COL] >= 0:
        off = math.hypot(tcp[0] - wf[F_RELEASED], tcp[1] - wf[F_RELEASED + 1])
        grip_zone = off < PICK_ZONE
    if grip_zone:
        for c in range(min(k, 63)):
            if c == wi[I_RELEASED_COL]:
                continue  # the cube just released: allowed in its zone anyway
            e = wi[i0 + 3 * MAX_ROWS + c]
            nearest = margin
            for r in range(n):
                g = wi[i0 + r]
                if g == proxy or not wi[i0 + 2 * MAX_ROWS + r]:
                    continue  # the held cube itself, or not the gripper's
                apart = math.sqrt(
                    (c_gxpos[g, 0] - c_gxpos[e, 0]) ** 2
                    + (c_gxpos[g, 1] - c_gxpos[e, 1]) ** 2
                    + (c_gxpos[g, 2] - c_gxpos[e, 2]) ** 2
                )
                if apart - su.m_rbound[g] - su.m_rbound[e] >= margin:
                    continue  # their bounding spheres are apart
                nearest = min(nearest, _mj_geom_distance(tab[T_M], tab[T_D], g, e, margin, 0))
            if nearest < margin:
                # -SLIDE, as the held cube, or SLIDE below where its nearest geom overlaps it
                wi[I_SLIDE_GRIP] |= 1 << c
                wf[e0 + c * ENV_F + E_GRIP_DEPTH] = min(0.0, nearest) - SLIDE


# -- entries called from Python (few arguments: the address table and the call's own) ---------


@numba.njit(cache=True, error_model="numpy")
def prepare_entry(
    tab: np.ndarray, req: np.ndarray, req_f: np.ndarray, src_qpos: np.ndarray, q0: np.ndarray
) -> None:  # pragma: no cover - compiled
    """:func:`prepare` (its own entry, for the Python API's contexts)."""
    prepare(tab, req, req_f, src_qpos, q0)


@numba.njit(cache=True, error_model="numpy")
def validate_entry(
    tab: np.ndarray, qs: np.ndarray, cum_flange: np.ndarray, cum_arm: np.ndarray
) -> tuple[int, int, int, int]:  # pragma: no cover - compiled
    """:func:`~dmptamp.sim._check_paths.validate_path` on the prepared context."""
    return validate_path(scene_of(tab), qs, cum_flange, cum_arm)


@numba.njit(cache=True, error_model="numpy")
def validate_qs_entry(
    tab: np.ndarray, qs: np.ndarray, extent: np.ndarray
) -> tuple[int, int, int, int]:  # pragma: no cover - compiled
    """:func:`~dmptamp.sim._check_paths.validate_path` on the prepared context, the sweep bounds
    computed here."""
    s = scene_of(tab)
    cum_f, cum_a = path_cums(s, qs, joint_trig(qs), extent)
    return validate_path(s, qs, cum_f, cum_a)


@numba.njit(cache=True, error_model="numpy")
def check_entry(
    tab: np.ndarray, q: np.ndarray, hit_only: bool
) -> tuple[int, int, float, float, float]:  # pragma: no cover - compiled
    """:func:`~dmptamp.sim._check_kernels.check_config` on the prepared context."""
    return check_config(scene_of(tab), q, hit_only)


@numba.njit(cache=True, error_model="numpy")
def valid_entry(tab: np.ndarray, q: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether ``q`` keeps the margin in the prepared context (hit-only check)."""
    return check_config(scene_of(tab), q, True)[0] < 0


@numba.njit(cache=True, error_model="numpy")
def clearance_entry(tab: np.ndarray, qs: np.ndarray) -> np.ndarray:  # pragma: no cover
    """:func:`~dmptamp.sim._check_kernels.config_clearance` at every waypoint of ``qs``, shape
    (n,) [m]."""
    s = scene_of(tab)
    out = np.empty(qs.shape[0])
    for i in range(qs.shape[0]):
        out[i] = config_clearance(s, qs[i])
    return out


@numba.njit(cache=True, error_model="numpy")
def zone_entry(tab: np.ndarray, q: np.ndarray) -> float:  # pragma: no cover - compiled
    """:func:`~dmptamp.sim._check_kernels.grasp_zone_left` with the robot at ``q``."""
    s = scene_of(tab)
    pose_rows(s, q)
    return grasp_zone_left(s)


@numba.njit(cache=True, error_model="numpy")
def poses_entry(tab: np.ndarray, q: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Every checked robot geom's world pose at ``q`` by the kernels' own kinematics, shape
    (n, 12): position (3), rotation row-major (9)."""
    s = scene_of(tab)
    pose_rows(s, q)
    out = np.empty((s.n, 12))
    for r in range(s.n):
        write_pose(s, r)
        g = s.ids[r]
        out[r, :3] = s.xpos[g]
        out[r, 3:] = s.xmat[g]
    return out
