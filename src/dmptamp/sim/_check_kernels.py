"""The collision checker's compiled inner loops: one configuration (private to :mod:`dmptamp.sim`).

The kernels pose the robot by its own forward kinematics (:func:`~dmptamp.sim.kinematics.
dh_frames`: every checked geom keeps one pose in the DH frame of its link, the gripper's with
its fingers as they stand) and measure exact distances with MuJoCo's own ``mj_geomDistance``
only for the pairs near contact (the library the ``mujoco`` package loads, bound by symbol name
through LLVM, so numba can cache the compiled code). The cubes do not move during a check, so the
whole scene's ``mj_kinematics`` runs once per context, not once per configuration.

A context lives in two workspace arrays: the checked robot geoms (their pose in their link's
frame, their extents), the environment's cubes (pose, half sizes) and the scalars of the check
(:class:`Scene` is their view). The kernels reach the workspace and MuJoCo's arrays through a
table of addresses (:data:`N_TABLE` entries, :mod:`dmptamp.sim._native`), so a call passes a
handful of arguments. This module checks one configuration (:func:`check_config`,
:func:`config_clearance`); the path validation is in :mod:`dmptamp.sim._check_paths`, applying a
context and the entries called from Python in :mod:`dmptamp.sim._check_context`.

The rules (documented on :meth:`dmptamp.sim.validation.Checker.validate`):

* the table is the half-space below its top: a geom's distance is the height of its lowest
  point (Σ_k |R_2k| h_k + r below its centre; exact over the table, a lower bound anywhere);
* a robot geom and a cube are measured with ``mj_geomDistance`` (GJK, exact for these convex
  primitives) when the distance of the geom's bounding sphere to the cube's box (a lower bound
  on their distance) is below the look-ahead, in order of that bound, until no pair left can be
  nearer than the nearest found;
* a held cube within the margin of a cube at the first waypoint, in its lift square, may slide
  along it while in the square: that pair's margin is -:data:`SLIDE`, steps 2 SLIDE near it;
  so may the gripper's geoms along a cube one of them is within the margin of there, and the
  open gripper's leaving a cube just released, the TCP in its zone (two touching cubes: the
  fingers around one stand at the other), their margin -SLIDE, or SLIDE below the nearest one's
  distance at the first waypoint where that is negative (the checker's primitives are
  conservative: they may overlap a cube the real fingers do not touch);
* conservative advancement per part (flange-rigid bodies, arm links) with their own sweep
  bounds, a step FAR times the one-sided safe one kept when both ends' clearances cover it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numba
import numpy as np
from llvmlite import binding
from numba import types

from dmptamp.sim._native import floats_at, ints_at
from dmptamp.sim.kinematics import dh_frames

_LIBRARY = next(iter(sorted(Path(mujoco.__file__).parent.glob("libmujoco.*"))), None)
if _LIBRARY is None:  # pragma: no cover - the mujoco wheel ships it
    raise ImportError(f"libmujoco not found next to {mujoco.__file__}")
binding.load_library_permanently(str(_LIBRARY))
# void mj_kinematics(const mjModel* m, mjData* d)
_mj_kinematics: Any = types.ExternalFunction(
    "mj_kinematics", types.void(types.uint64, types.uint64)
)
# mjtNum mj_geomDistance(const mjModel* m, mjData* d, int geom1, int geom2,
#                        mjtNum distmax, mjtNum fromto[6])
_mj_geom_distance: Any = types.ExternalFunction(
    "mj_geomDistance",
    types.float64(types.uint64, types.uint64, types.intc, types.intc, types.float64, types.uint64),
)
# void mju_mat2Quat(mjtNum quat[4], const mjtNum mat[9])
_mju_mat2quat: Any = types.ExternalFunction("mju_mat2Quat", types.void(types.uint64, types.uint64))
# Distance up to which the checker measures the gripper's (and held cube's) clearance exactly,
# and the arm links' (further from everything, with a looser motion bound) [m].
LOOKAHEAD = 0.05
ARM_LOOKAHEAD = 0.15
# Closest the gripper may come to the table while it grasps or sets down a cube (inside the
# margin: closed on a cube standing on the table, the 2F-85's pads are 3.9 mm above it) [m].
TOUCH = 0.001
PICK_ZONE = 0.015  # TCP within this of a pick target's centre (XY): contacts with it allowed [m]
# Deepest a held cube may be in a cube it stood against (within the margin of it at the path's
# first waypoint) while it slides up along it in its lift square, at a checked configuration;
# steps of 2 SLIDE near it keep it within 2 SLIDE between checks [m]. MuJoCo's soft contacts
# leave cubes pushed against each other a fraction of a millimetre into each other.
SLIDE = TOUCH
# The validation tries a step FAR times the one-sided safe one (kept if both ends' clearances
# cover it); 1.5 took the fewest checks on the 8-move comparison tasks (2: 16, 1.3: 13, 1.5: 12)
FAR = 1.5

#: Most robot geoms a context checks (the UR5e + 2F-85 check 22, 23 with a held cube).
MAX_ROWS = 32
# Per robot row: pose in its link's DH frame (rotation row-major 9, position 3), half sizes (3),
# radius, bounding radius. A capsule (or a cylinder, counted as its capsule: at most r too low,
# conservative) has half sizes (0, 0, half length).
ROW_F = 17
# Per environment cube: centre (3), rotation row-major (9), half sizes (3), bounding radius, and
# the deepest the gripper may be in it while it slides along it (E_GRIP_DEPTH).
ENV_F = 17
E_GRIP_DEPTH = 16

# -- the workspace's scalars (float block) --
F_TABLE_TOP = 0  # z of the table's top [m]
F_ENV_TOP = 1  # the environment's top, z [m]
F_CUBES_TOP = 2  # the highest point of the cubes not held, z [m]
F_SAFETY = 3  # the margin m [m]
F_ZONE_HALF = 4  # half side of the lift and target squares of the held cube [m]
F_LIFT = 5  # lift square centre x, y
F_CELL = 7  # target cell centre x, y
F_PICK = 9  # pick target centre x, y
F_RELEASED = 11  # the cube just released, centre x, y
F_RHO = 13  # the flange-rigid geoms' reach from the flange axis through the TCP [m]
F_EXT = 14  # ... and from the TCP [m]
F_BASE = 16  # the arm base in the world (12: rotation row-major, position)
F_TCP = 28  # the TCP in the flange frame (3)
F_HEADER = 32
# -- the workspace's ints --
I_NROWS = 0
I_NENV = 1
I_PROXY_ROW = 2  # the held-cube proxy's row, or -1
I_PICK_COL = 3  # the pick target's environment column, or -1
I_RELEASED_COL = 4
I_HAS_LIFT = 5
I_HAS_CELL = 6
I_PROXY = 7  # the proxy's geom id
I_TABLE = 8  # the table's geom id
I_SLIDE = 9  # bit c set: the held cube may slide along environment column c in its lift square
I_SLIDE_GRIP = 10  # bit c set: the gripper's geoms may slide along column c (_grip_slide_left)
I_HEADER = 16

# -- the address table --
T_M = 0  # mjModel* of the checker
T_D = 1  # mjData* of the checker
T_WS_F = 2  # workspace floats
T_WS_I = 3  # workspace ints
T_NWS_F = 4  # their lengths
T_NWS_I = 5
T_XPOS = 6  # checker data geom_xpos (ngeom, 3)
T_XMAT = 7  # checker data geom_xmat (ngeom, 9)
T_NGEOM = 8
T_SCRATCH = 9  # scratch floats (frames, centres, pair lists)
T_NSCRATCH = 10
N_TABLE = 32  # entries 11.. belong to the checker's set-up (_check_context.py, validation.py)


class Scene(NamedTuple):
    """One context as the kernels read it: views into the workspace and the checker's data."""

    m: int  # mjModel* of the checker
    d: int  # mjData* of the checker
    n: int  # robot rows
    k: int  # environment cubes
    fh: np.ndarray  # the workspace's scalars (F_*)
    ih: np.ndarray  # the workspace's ints (I_*)
    ids: np.ndarray  # robot geom ids (n,)
    link: np.ndarray  # the DH frame each is rigid with, 2..6 (n,)
    flange: np.ndarray  # 1 where rigid with the flange (n,)
    rows: np.ndarray  # (n, ROW_F)
    env_ids: np.ndarray  # environment cube geom ids (k,)
    env: np.ndarray  # (k, ENV_F)
    xpos: np.ndarray  # checker data geom_xpos (ngeom, 3), written for the geoms measured
    xmat: np.ndarray  # checker data geom_xmat (ngeom, 9)
    frames: np.ndarray  # scratch: the DH frames (7, 12)
    cen: np.ndarray  # scratch: the rows' centres (MAX_ROWS, 3)
    low: np.ndarray  # scratch: the rows' lowest points over the table (MAX_ROWS,)
    rz: np.ndarray  # scratch: the rows' world rotation's third row (MAX_ROWS, 3)
    pair_lb: np.ndarray  # scratch: lower bounds of candidate pairs
    pair_rc: np.ndarray  # scratch: their row * k + column (float-coded ints)


def workspace_sizes(n_cubes: int) -> tuple[int, int, int]:
    """Lengths of the float and int workspaces and of the scratch for ``n_cubes`` cubes."""
    n_f = F_HEADER + MAX_ROWS * ROW_F + max(n_cubes, 1) * ENV_F
    n_i = I_HEADER + 3 * MAX_ROWS + max(n_cubes, 1)
    n_pairs = MAX_ROWS * max(n_cubes, 1)
    n_s = 7 * 12 + MAX_ROWS * 7 + 2 * n_pairs
    return n_f, n_i, n_s


@numba.njit(cache=True, error_model="numpy")
def scene_of(tab: np.ndarray) -> Scene:  # pragma: no cover - compiled
    """The :class:`Scene` the address table points at."""
    wf = floats_at(tab[T_WS_F], tab[T_NWS_F])
    wi = ints_at(tab[T_WS_I], tab[T_NWS_I])
    n, k = wi[I_NROWS], wi[I_NENV]
    ng = tab[T_NGEOM]
    sc = floats_at(tab[T_SCRATCH], tab[T_NSCRATCH])
    r0 = F_HEADER
    e0 = F_HEADER + MAX_ROWS * ROW_F
    i0 = I_HEADER
    s1 = 7 * 12
    s2 = s1 + 3 * MAX_ROWS
    s3 = s2 + MAX_ROWS
    s4 = s3 + 3 * MAX_ROWS
    n_pairs = (tab[T_NSCRATCH] - s4) // 2
    return Scene(
        tab[T_M],
        tab[T_D],
        n,
        k,
        wf[:F_HEADER],
        wi[:I_HEADER],
        wi[i0 : i0 + n],
        wi[i0 + MAX_ROWS : i0 + MAX_ROWS + n],
        wi[i0 + 2 * MAX_ROWS : i0 + 2 * MAX_ROWS + n],
        wf[r0 : r0 + n * ROW_F].reshape((n, ROW_F)),
        wi[i0 + 3 * MAX_ROWS : i0 + 3 * MAX_ROWS + k],
        wf[e0 : e0 + k * ENV_F].reshape((k, ENV_F)),
        floats_at(tab[T_XPOS], 3 * ng).reshape((ng, 3)),
        floats_at(tab[T_XMAT], 9 * ng).reshape((ng, 9)),
        sc[:s1].reshape((7, 12)),
        sc[s1:s2].reshape((MAX_ROWS, 3)),
        sc[s2:s3],
        sc[s3:s4].reshape((MAX_ROWS, 3)),
        sc[s4 : s4 + n_pairs],
        sc[s4 + n_pairs : s4 + 2 * n_pairs],
    )


# -- robot geometry -------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def pose_rows(s: Scene, q: np.ndarray) -> None:  # pragma: no cover - compiled
    """Frames at ``q``, and every row's centre, lowest point over the table and rotation's
    third row (``s.cen``, ``s.low``, ``s.rz``)."""
    f = s.frames
    dh_frames(q, s.fh[F_BASE : F_BASE + 12], f)
    table_top = s.fh[F_TABLE_TOP]
    for r in range(s.n):
        k = s.link[r]
        row = s.rows[r]
        for a in range(3):
            s.cen[r, a] = (
                f[k, 3 * a] * row[9] + f[k, 3 * a + 1] * row[10] + f[k, 3 * a + 2] * row[11]
                + f[k, 9 + a]
            )  # fmt: skip
        drop = row[15]  # the radius
        for b in range(3):
            rzb = f[k, 6] * row[b] + f[k, 7] * row[3 + b] + f[k, 8] * row[6 + b]
            s.rz[r, b] = rzb
            drop += abs(rzb) * row[12 + b]
        s.low[r] = s.cen[r, 2] - drop - table_top


@numba.njit(cache=True, error_model="numpy")
def write_pose(s: Scene, r: int) -> None:  # pragma: no cover - compiled
    """Write row ``r``'s world pose into the checker's data (for ``mj_geomDistance``)."""
    f = s.frames
    k = s.link[r]
    g = s.ids[r]
    row = s.rows[r]
    for a in range(3):
        s.xpos[g, a] = s.cen[r, a]
        for b in range(3):
            s.xmat[g, 3 * a + b] = (
                f[k, 3 * a] * row[b] + f[k, 3 * a + 1] * row[3 + b] + f[k, 3 * a + 2] * row[6 + b]
            )


@numba.njit(cache=True, error_model="numpy")
def tcp_xy(s: Scene) -> tuple[float, float]:  # pragma: no cover - compiled
    """The TCP's world XY in the posed frames."""
    f = s.frames
    t = s.fh[F_TCP : F_TCP + 3]
    x = f[6, 0] * t[0] + f[6, 1] * t[1] + f[6, 2] * t[2] + f[6, 9]
    y = f[6, 3] * t[0] + f[6, 4] * t[1] + f[6, 5] * t[2] + f[6, 10]
    return x, y


@numba.njit(cache=True, error_model="numpy")
def sphere_box_bound(s: Scene, r: int, c: int) -> float:  # pragma: no cover - compiled
    """Lower bound on the distance of row ``r`` to cube ``c``: the distance of the row's
    bounding sphere to the cube's box (0 where they overlap)."""
    e = s.env[c]
    dx = s.cen[r, 0] - e[0]
    dy = s.cen[r, 1] - e[1]
    dz = s.cen[r, 2] - e[2]
    out = 0.0
    for a in range(3):  # the offset in the box's axes (columns of its rotation)
        along = dx * e[3 + a] + dy * e[6 + a] + dz * e[9 + a]
        over = abs(along) - e[12 + a]
        if over > 0.0:
            out += over * over
    return math.sqrt(out) - s.rows[r, 16]


# -- zones where a movement touches on purpose ----------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def _lift_left(s: Scene) -> float:  # pragma: no cover - compiled
    """How far the held cube's centre is inside its lift square, or <= 0 if not [m]."""
    if not s.ih[I_HAS_LIFT]:
        return -1.0
    r = s.ih[I_PROXY_ROW]
    off = max(abs(s.cen[r, 0] - s.fh[F_LIFT]), abs(s.cen[r, 1] - s.fh[F_LIFT + 1]))
    return s.fh[F_ZONE_HALF] - off


@numba.njit(cache=True, error_model="numpy")
def _grip_slide_left(s: Scene) -> float:  # pragma: no cover - compiled
    """How far the gripper is inside the zone where it may slide along the cubes it stood
    against (the held cube's lift square; with no cube held, the zone of the cube just
    released), or <= 0 if not [m]."""
    if s.ih[I_PROXY_ROW] >= 0:
        return _lift_left(s)
    if s.ih[I_RELEASED_COL] < 0:
        return -1.0
    tx, ty = tcp_xy(s)
    return PICK_ZONE - math.hypot(tx - s.fh[F_RELEASED], ty - s.fh[F_RELEASED + 1])


@numba.njit(cache=True, error_model="numpy")
def _slides(s: Scene, r: int, c: int) -> bool:  # pragma: no cover - compiled
    """Whether row ``r`` (the held cube, or a geom of the gripper) may slide along environment
    column ``c`` where it is allowed to (:func:`_slide_left`)."""
    if c >= 63:
        return False
    if r == s.ih[I_PROXY_ROW]:
        return r >= 0 and (s.ih[I_SLIDE] >> c) & 1 == 1
    return s.flange[r] > 0 and (s.ih[I_SLIDE_GRIP] >> c) & 1 == 1


@numba.njit(cache=True, error_model="numpy")
def _slide_left(s: Scene, r: int) -> float:  # pragma: no cover - compiled
    """How far row ``r`` is inside the zone where it may slide along the cubes it stood
    against, or <= 0 if not (or if it has none) [m]."""
    p_row = s.ih[I_PROXY_ROW]
    if r == p_row:
        return _lift_left(s) if p_row >= 0 and s.ih[I_SLIDE] != 0 else -1.0
    if s.flange[r] > 0 and s.ih[I_SLIDE_GRIP] != 0:
        return _grip_slide_left(s)
    return -1.0


@numba.njit(cache=True, error_model="numpy")
def _proxy_zone_left(s: Scene) -> float:  # pragma: no cover - compiled
    """How far the held cube's centre is inside its lift square or the target cell's square,
    or <= 0 if in neither [m]."""
    r = s.ih[I_PROXY_ROW]
    x, y = s.cen[r, 0], s.cen[r, 1]
    half = s.fh[F_ZONE_HALF]
    left = _lift_left(s)
    if s.ih[I_HAS_CELL]:
        left = max(left, half - max(abs(x - s.fh[F_CELL]), abs(y - s.fh[F_CELL + 1])))
    return left


@numba.njit(cache=True, error_model="numpy")
def grasp_zone_left(s: Scene) -> float:  # pragma: no cover - compiled
    """How far the posed gripper is inside a zone where it grasps or sets down a cube (the TCP
    near the pick target or the cube just released, the held cube in its lift square or the
    target cell), or <= 0 outside every one [m]."""
    left = -1.0
    tx, ty = tcp_xy(s)
    if s.ih[I_PICK_COL] >= 0:
        left = max(left, PICK_ZONE - math.hypot(tx - s.fh[F_PICK], ty - s.fh[F_PICK + 1]))
    if s.ih[I_RELEASED_COL] >= 0:
        off = math.hypot(tx - s.fh[F_RELEASED], ty - s.fh[F_RELEASED + 1])
        left = max(left, PICK_ZONE - off)
    if s.ih[I_PROXY_ROW] >= 0:
        left = max(left, _proxy_zone_left(s))
    return left


@numba.njit(cache=True, error_model="numpy")
def _skipped(s: Scene) -> tuple[int, int, float]:  # pragma: no cover - compiled
    """The environment columns the gripper may touch now (the pick target while closing around
    it, the cube just released while the open gripper surrounds it: the TCP inside their zone;
    -1 for none) and the distance to the nearest such zone's edge (LOOKAHEAD if none) [m]."""
    tx, ty = tcp_xy(s)
    zone_left = LOOKAHEAD
    skip1, skip2 = -1, -1
    col = s.ih[I_PICK_COL]
    if col >= 0:
        off = math.hypot(tx - s.fh[F_PICK], ty - s.fh[F_PICK + 1])
        if off < PICK_ZONE:
            zone_left = min(zone_left, PICK_ZONE - off)
            skip1 = col
    col = s.ih[I_RELEASED_COL]
    if col >= 0:
        off = math.hypot(tx - s.fh[F_RELEASED], ty - s.fh[F_RELEASED + 1])
        if off < PICK_ZONE:
            zone_left = min(zone_left, PICK_ZONE - off)
            skip2 = col
    return skip1, skip2, zone_left


@numba.njit(cache=True, error_model="numpy")
def _near_pairs(
    s: Scene, cutoff_flange: float, cutoff_arm: float, skip1: int, skip2: int
) -> int:  # pragma: no cover - compiled
    """Candidate (row, cube) pairs whose lower bound is below the row's cutoff, sorted by it
    into ``s.pair_lb`` / ``s.pair_rc``; their count."""
    count = 0
    k = s.k
    for c in range(k):
        if c == skip1 or c == skip2:
            continue
        e = s.env[c]
        for r in range(s.n):
            cut = cutoff_flange if s.flange[r] else cutoff_arm
            # bounding spheres first (cheap), then the sphere against the box
            dx, dy, dz = s.cen[r, 0] - e[0], s.cen[r, 1] - e[1], s.cen[r, 2] - e[2]
            reach = cut + s.rows[r, 16] + e[15]
            if dx * dx + dy * dy + dz * dz >= reach * reach:
                continue
            lb = sphere_box_bound(s, r, c)
            if lb < cut:
                # insertion into the sorted list (a few pairs at most)
                j = count
                while j > 0 and s.pair_lb[j - 1] > lb:
                    s.pair_lb[j] = s.pair_lb[j - 1]
                    s.pair_rc[j] = s.pair_rc[j - 1]
                    j -= 1
                s.pair_lb[j] = lb
                s.pair_rc[j] = r * k + c
                count += 1
    return count


# -- one configuration ------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def check_config(
    s: Scene, q: np.ndarray, hit_only: bool
) -> tuple[int, int, float, float, float]:  # pragma: no cover - compiled
    """One configuration: ``(hit1, hit2, flange, arm, floor)``, the hit pair -1, -1 if none.

    ``flange`` and ``arm`` are lower bounds on the distance to the environment of the
    flange-rigid geoms and of the other arm geoms [m], exact up to :data:`LOOKAHEAD` and
    :data:`ARM_LOOKAHEAD`, the flange bound capped at the edge of an allowed-contact zone plus the
    margin; ``floor`` is the smallest step the flange part may take (2m, or 2 :data:`TOUCH`
    where the gripper is near the table). With ``hit_only`` only the pairs that may lie inside
    the margin are measured (the clearances are then not exact).
    """
    pose_rows(s, q)
    safety = s.fh[F_SAFETY]
    table_top, env_top = s.fh[F_TABLE_TOP], s.fh[F_ENV_TOP]
    p_row = s.ih[I_PROXY_ROW]
    arm, arm_row = np.inf, -1
    gripper, gripper_row = np.inf, -1
    flange = np.inf
    for r in range(s.n):
        h = s.low[r]
        if s.flange[r]:
            flange = min(flange, h)
            if r != p_row and h < gripper:
                gripper, gripper_row = h, r
        elif h < arm:
            arm, arm_row = h, r
    proxy_h = s.low[p_row] if p_row >= 0 else np.inf
    floor = 2.0 * safety
    gap_f, gap_a = flange + table_top - env_top, arm + table_top - env_top
    if (gap_f > LOOKAHEAD and gap_a > ARM_LOOKAHEAD) or (
        hit_only and min(gap_f, gap_a) >= safety
    ):  # above everything
        return -1, -1, gap_f, gap_a, floor
    best_f, best_a = max(LOOKAHEAD, gap_f), max(ARM_LOOKAHEAD, gap_a)
    # An allowed contact stays allowed only inside its zone: the step is capped by the
    # distance to the zone's edge (no point moves further than the bound).
    zone_left = LOOKAHEAD
    table = s.ih[I_TABLE]
    # -- the table
    if arm < safety:
        return s.ids[arm_row], table, 0.0, 0.0, floor
    best_a = min(best_a, arm)
    if proxy_h < LOOKAHEAD:
        left = _proxy_zone_left(s)
        if left > 0.0:  # off the table where it stood, or down in the target cell
            zone_left = min(zone_left, left)
        elif proxy_h < safety:
            return s.ih[I_PROXY], table, 0.0, 0.0, floor
        else:
            best_f = min(best_f, proxy_h)
    if gripper < 2.0 * safety + TOUCH:
        # the gripper may be (or get) within the margin of the table in a grasp zone (below):
        # the shortest step 2 TOUCH keeps it off the table between checks
        floor = 2.0 * TOUCH
    if gripper < LOOKAHEAD:
        # grasping or setting down a cube, the pads may come closer than the margin to the
        # table, not closer than TOUCH: inside such a zone that pair's margin is TOUCH
        left = grasp_zone_left(s)
        if left > 0.0:
            if gripper < TOUCH:
                return s.ids[gripper_row], table, 0.0, 0.0, floor
            zone_left = min(zone_left, left)
            best_f = min(best_f, gripper + (safety - TOUCH))
        elif gripper < safety:
            return s.ids[gripper_row], table, 0.0, 0.0, floor
        else:
            best_f = min(best_f, gripper)
    # -- the cubes
    lowest = min(flange, arm) + table_top
    if s.k == 0 or lowest > s.fh[F_CUBES_TOP] + ARM_LOOKAHEAD:
        return -1, -1, min(best_f, zone_left + safety), best_a, floor
    skip1, skip2, cube_zone_left = _skipped(s)
    zone_left = min(zone_left, cube_zone_left)
    cut_f, cut_a = (safety, safety) if hit_only else (LOOKAHEAD, ARM_LOOKAHEAD)
    count = _near_pairs(s, cut_f, cut_a, skip1, skip2)
    sliding = s.ih[I_SLIDE] != 0 or s.ih[I_SLIDE_GRIP] != 0
    written = -1
    for o in range(count):
        rc = int(s.pair_rc[o])
        r, c = rc // s.k, rc % s.k
        fl = s.flange[r] > 0
        best = best_f if fl else best_a
        # sliding along a cube it (or the gripper) stood against, in its zone: the pair's margin
        # is -SLIDE (its clearance counts from there), steps of 2 SLIDE near it, capped at the
        # zone's edge
        slide_left = _slide_left(s, r) if sliding and _slides(s, r, c) else -1.0
        slide = slide_left > 0.0
        shift, depth = 0.0, 0.0
        if slide:
            depth = -SLIDE if r == p_row else s.env[c, E_GRIP_DEPTH]
            shift = safety - depth
            zone_left = min(zone_left, slide_left)
            if s.pair_lb[o] + SLIDE < floor:  # lb: a lower bound on its distance
                floor = 2.0 * SLIDE
        if s.pair_lb[o] + shift >= best:
            continue  # no nearer than the nearest pair found
        if r != written:
            write_pose(s, r)
            written = r
        g, e = s.ids[r], s.env_ids[c]
        dist = _mj_geom_distance(s.m, s.d, g, e, best, 0)
        if slide:
            if dist < depth:
                return g, e, 0.0, 0.0, floor
            best_f = min(best_f, dist + shift)
            continue
        if dist < safety:
            return g, e, 0.0, 0.0, floor
        if fl:
            best_f = min(best_f, dist)
        else:
            best_a = min(best_a, dist)
    # the zone cap is a distance the TCP may move, the clearance one that keeps the margin
    return -1, -1, min(best_f, zone_left + safety), best_a, floor


@numba.njit(cache=True, error_model="numpy")
def config_clearance(s: Scene, q: np.ndarray) -> float:  # pragma: no cover - compiled
    """The smallest distance of the robot and the held cube to the table and the cubes at
    ``q``, capped at :data:`LOOKAHEAD` (exact below it), leaving out the contacts a grasp or a
    set-down makes on purpose: the gripper and the held cube against the table inside a grasp
    zone, the pick target and the cube just released while the TCP is inside theirs, the held
    cube and the gripper against the cubes they slide along inside its lift square [m]."""
    pose_rows(s, q)
    nearest = LOOKAHEAD
    in_zone = grasp_zone_left(s) > 0.0
    p_row = s.ih[I_PROXY_ROW]
    for r in range(s.n):
        if r == p_row:
            if _proxy_zone_left(s) <= 0.0:
                nearest = min(nearest, s.low[r])
        elif not (s.flange[r] and in_zone):
            nearest = min(nearest, s.low[r])
    if s.k == 0:
        return nearest
    skip1, skip2, _ = _skipped(s)
    count = _near_pairs(s, LOOKAHEAD, LOOKAHEAD, skip1, skip2)
    written = -1
    for o in range(count):
        if s.pair_lb[o] >= nearest:
            break  # sorted: no pair left can be nearer
        rc = int(s.pair_rc[o])
        r, c = rc // s.k, rc % s.k
        if r != written:
            write_pose(s, r)
            written = r
        if _slides(s, r, c) and _slide_left(s, r) > 0.0:
            continue  # sliding up along the cube it stood against
        dist = _mj_geom_distance(s.m, s.d, s.ids[r], s.env_ids[c], nearest, 0)
        nearest = min(nearest, dist)
    return nearest
