"""The collision checker's inner loop, compiled: one configuration, and a whole path.

:class:`~dmptamp.sim.world.World` sets the checker up (which geoms are the robot's, the held
cube's proxy, the zones where contacts are allowed) and calls these kernels; they call MuJoCo's
own C functions ``mj_kinematics`` and ``mj_geomDistance`` (the library the ``mujoco`` package
loads, bound by symbol name through LLVM, so numba can cache the compiled code), which keeps a
validation free of Python per configuration.

The rules are those documented on ``World.validate`` and ``World._check_config``:

* the table is the half-space below its top: a geom's distance is the height of its lowest
  point (Σ_k |R_2k| h_k + r below its centre; exact over the table, a lower bound anywhere);
* a robot geom and a cube whose bounding spheres come nearer than the look-ahead are measured
  with ``mj_geomDistance`` (GJK, exact for these convex primitives), nearest spheres first,
  until no pair left can be nearer than the nearest found;
* conservative advancement per part (flange-rigid bodies, arm links) with their own sweep
  bounds, a step FAR times the one-sided safe one kept when both ends' clearances cover it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import mujoco
import numba
import numpy as np
from llvmlite import binding
from numba import types

_LIBRARY = next(iter(sorted(Path(mujoco.__file__).parent.glob("libmujoco.*"))), None)
if _LIBRARY is None:  # pragma: no cover - the mujoco wheel ships it
    raise ImportError(f"libmujoco not found next to {mujoco.__file__}")
binding.load_library_permanently(str(_LIBRARY))
# void mj_kinematics(const mjModel* m, mjData* d)
_mj_kinematics: Any = types.ExternalFunction(
    "mj_kinematics", types.void(types.uint64, types.uint64)
)
# mjtNum mj_geomDistance(const mjModel* m, const mjData* d, int geom1, int geom2,
#                        mjtNum distmax, mjtNum fromto[6])
_mj_geom_distance: Any = types.ExternalFunction(
    "mj_geomDistance",
    types.float64(types.uint64, types.uint64, types.intc, types.intc, types.float64, types.uint64),
)

# Distance up to which the checker measures the gripper's (and held cube's) clearance exactly,
# and the arm links' (further from everything, with a looser motion bound) [m].
LOOKAHEAD = 0.05
ARM_LOOKAHEAD = 0.15
# Closest the gripper may come to the table while it grasps or sets down a cube (inside the
# margin: closed on a cube standing on the table, the 2F-85's pads are 3.9 mm above it) [m].
TOUCH = 0.001
PICK_ZONE = 0.015  # TCP within this of a pick target's centre (XY): contacts with it allowed [m]
# The validation tries a step FAR times the one-sided safe one (kept if both ends' clearances
# cover it); 1.5 took the fewest checks on the 8-move comparison tasks (2: 16, 1.3: 13, 1.5: 12)
FAR = 1.5

# fparams: the scalars of one check
F_TABLE_TOP, F_ENV_TOP, F_CUBES_TOP, F_SAFETY, F_ZONE_HALF = 0, 1, 2, 3, 4
F_LIFT_X, F_LIFT_Y, F_HAS_LIFT, F_CELL_X, F_CELL_Y, F_HAS_CELL, F_HIT_ONLY = 5, 6, 7, 8, 9, 10, 11
N_FPARAMS = 12
# iparams: ids
I_TCP, I_PROXY, I_TABLE, I_PICK_BODY, I_PICK_COL, I_RELEASED_BODY, I_RELEASED_COL, I_PROXY_ROW = (
    range(8)
)
N_IPARAMS = 8


@numba.njit(cache=True)
def _tip_offset(site_xpos: np.ndarray, xpos: np.ndarray, tcp: int, body: int) -> float:
    return math.hypot(site_xpos[tcp, 0] - xpos[body, 0], site_xpos[tcp, 1] - xpos[body, 1])


@numba.njit(cache=True)
def _proxy_zone_left(geom_xpos: np.ndarray, fp: np.ndarray, proxy: int) -> float:
    """How far the held cube's centre is inside its lift square or the target cell's square,
    or <= 0 if in neither [m]."""
    x, y = geom_xpos[proxy, 0], geom_xpos[proxy, 1]
    half = fp[F_ZONE_HALF]
    left = -1.0
    if fp[F_HAS_LIFT] > 0.0:
        left = half - max(abs(x - fp[F_LIFT_X]), abs(y - fp[F_LIFT_Y]))
    if fp[F_HAS_CELL] > 0.0:
        left = max(left, half - max(abs(x - fp[F_CELL_X]), abs(y - fp[F_CELL_Y])))
    return left


@numba.njit(cache=True)
def grasp_zone_left(
    site_xpos: np.ndarray,
    body_xpos: np.ndarray,
    geom_xpos: np.ndarray,
    fp: np.ndarray,
    ip: np.ndarray,
) -> float:  # pragma: no cover - compiled
    """How far the gripper is inside a zone where it grasps or sets down a cube (the TCP near
    the pick target or the cube just released, the held cube in its lift square or the target
    cell), or <= 0 outside every one [m]."""
    left = -1.0
    for body in (ip[I_PICK_BODY], ip[I_RELEASED_BODY]):
        if body >= 0:
            left = max(left, PICK_ZONE - _tip_offset(site_xpos, body_xpos, ip[I_TCP], body))
    if ip[I_PROXY_ROW] >= 0:
        left = max(left, _proxy_zone_left(geom_xpos, fp, ip[I_PROXY]))
    return left


@numba.njit(cache=True)
def check_config(
    mp: int,
    dp: int,
    q: np.ndarray,
    scene: tuple[np.ndarray, ...],
    rows: tuple[np.ndarray, ...],
    env_cubes: np.ndarray,
    fp: np.ndarray,
    ip: np.ndarray,
) -> tuple[int, int, float, float, float]:  # pragma: no cover - compiled
    """One configuration: ``(hit1, hit2, flange, arm, floor)``, the hit pair -1, -1 if none.

    ``scene`` holds views into the checker's MuJoCo structs: the arm's qpos addresses, qpos,
    geom_xpos, geom_xmat, site_xpos, body xpos and geom_rbound.

    ``rows`` holds the checked robot geoms: ids, the half sizes (n, 3) and radii of their
    lowest-point rule, the look-ahead per row, whether rigid with the flange (0/1), and the
    row indices of the arm links, of the gripper (flange-rigid but the proxy) and of all
    flange-rigid geoms.
    """
    qadr, qpos, geom_xpos, geom_xmat, site_xpos, body_xpos, rbound = scene
    ids, half, radius, limit, is_flange, i_arm, i_gripper, i_flange = rows
    safety = fp[F_SAFETY]
    table_top = fp[F_TABLE_TOP]
    tcp, proxy, table = ip[I_TCP], ip[I_PROXY], ip[I_TABLE]
    for j in range(qadr.shape[0]):
        qpos[qadr[j]] = q[j]
    _mj_kinematics(mp, dp)
    n = ids.shape[0]
    h = np.empty(n)  # each geom's lowest point over the table top
    for r in range(n):
        g = ids[r]
        drop = abs(geom_xmat[g, 6]) * half[r, 0] + abs(geom_xmat[g, 7]) * half[r, 1]
        h[r] = geom_xpos[g, 2] - drop - abs(geom_xmat[g, 8]) * half[r, 2] - radius[r] - table_top
    arm, arm_row = np.inf, -1
    for r in i_arm:
        if h[r] < arm:
            arm, arm_row = h[r], r
    gripper, gripper_row = np.inf, -1
    for r in i_gripper:
        if h[r] < gripper:
            gripper, gripper_row = h[r], r
    flange = np.inf
    for r in i_flange:
        flange = min(flange, h[r])
    prow = ip[I_PROXY_ROW]
    proxy_h = h[prow] if prow >= 0 else np.inf
    best_f, best_a = LOOKAHEAD, ARM_LOOKAHEAD
    floor = 2.0 * safety
    env_top = fp[F_ENV_TOP]
    if not math.isnan(env_top):
        gap_f, gap_a = flange + table_top - env_top, arm + table_top - env_top
        if (gap_f > LOOKAHEAD and gap_a > ARM_LOOKAHEAD) or (
            fp[F_HIT_ONLY] > 0.0 and min(gap_f, gap_a) >= safety
        ):  # above everything
            return -1, -1, gap_f, gap_a, floor
        best_f, best_a = max(best_f, gap_f), max(best_a, gap_a)
    # An allowed contact stays allowed only inside its zone: the step is capped by the
    # distance to the zone's edge (no point moves further than the bound).
    zone_left = LOOKAHEAD
    # -- the table
    if arm < safety:
        return ids[arm_row], table, 0.0, 0.0, floor
    best_a = min(best_a, arm)
    if proxy_h < LOOKAHEAD:
        left = _proxy_zone_left(geom_xpos, fp, proxy)
        if left > 0.0:  # off the table where it stood, or down in the target cell
            zone_left = min(zone_left, left)
        elif proxy_h < safety:
            return proxy, table, 0.0, 0.0, floor
        else:
            best_f = min(best_f, proxy_h)
    if gripper < 2.0 * safety + TOUCH:
        # the gripper may be (or get) within the margin of the table in a grasp zone (below):
        # the shortest step 2 TOUCH keeps it off the table between checks
        floor = 2.0 * TOUCH
    if gripper < LOOKAHEAD:
        # grasping or setting down a cube, the pads may come closer than the margin to the
        # table, not closer than TOUCH: inside such a zone that pair's margin is TOUCH
        left = grasp_zone_left(site_xpos, body_xpos, geom_xpos, fp, ip)
        if left > 0.0:
            if gripper < TOUCH:
                return ids[gripper_row], table, 0.0, 0.0, floor
            zone_left = min(zone_left, left)
            best_f = min(best_f, gripper + (safety - TOUCH))
        elif gripper < safety:
            return ids[gripper_row], table, 0.0, 0.0, floor
        else:
            best_f = min(best_f, gripper)
    # -- the cubes
    k = env_cubes.shape[0]
    lowest = min(flange, arm) + table_top
    if k == 0 or lowest > fp[F_CUBES_TOP] + ARM_LOOKAHEAD:
        return -1, -1, min(best_f, zone_left + safety), best_a, floor
    # cubes the gripper may touch while the TCP is near them: the pick target (closing around
    # it) and the cube just released (the open gripper surrounds it) are skipped while the TCP
    # is inside their zone
    skip = np.zeros(k, dtype=np.bool_)
    for body, col in ((ip[I_PICK_BODY], ip[I_PICK_COL]), (ip[I_RELEASED_BODY], ip[I_RELEASED_COL])):
        if col >= 0:
            off = _tip_offset(site_xpos, body_xpos, tcp, body)
            if off < PICK_ZONE:
                zone_left = min(zone_left, PICK_ZONE - off)
                skip[col] = True
    hit_only = fp[F_HIT_ONLY] > 0.0
    pair_r = np.empty(n * k, dtype=np.int64)
    pair_c = np.empty(n * k, dtype=np.int64)
    lower = np.empty(n * k)
    count = 0
    for c in range(k):
        if skip[c]:
            continue
        e = env_cubes[c]
        for r in range(n):
            g = ids[r]
            dx = geom_xpos[g, 0] - geom_xpos[e, 0]
            dy = geom_xpos[g, 1] - geom_xpos[e, 1]
            dz = geom_xpos[g, 2] - geom_xpos[e, 2]
            lb = math.sqrt(dx * dx + dy * dy + dz * dz) - rbound[g] - rbound[e]
            if lb < (safety if hit_only else limit[r]):
                pair_r[count], pair_c[count], lower[count] = r, c, lb
                count += 1
    order = np.argsort(lower[:count])
    for o in order:
        r, c = pair_r[o], pair_c[o]
        fl = is_flange[r] > 0
        best = best_f if fl else best_a
        if lower[o] >= best:
            continue  # no nearer than the nearest pair found
        g, e = ids[r], env_cubes[c]
        dist = _mj_geom_distance(mp, dp, g, e, best, 0)
        if dist < safety:
            return g, e, 0.0, 0.0, floor
        if fl:
            best_f = min(best_f, dist)
        else:
            best_a = min(best_a, dist)
    # the zone cap is a distance the TCP may move, the clearance one that keeps the margin
    return -1, -1, min(best_f, zone_left + safety), best_a, floor


@numba.njit(cache=True)
def _cum_at(cum: np.ndarray, u: float) -> float:
    """The piecewise-linear cumulative bound ``cum`` (cum[i] at waypoint i) at parameter u."""
    i = min(int(u), cum.shape[0] - 2)
    return cum[i] + (u - i) * (cum[i + 1] - cum[i])


@numba.njit(cache=True)
def _advance(cum: np.ndarray, u: float, dist: float) -> float:
    """The path parameter ``dist`` further than ``u`` along ``cum``."""
    target = _cum_at(cum, u) + dist
    last = cum.shape[0] - 1
    if target >= cum[last]:
        return float(last)
    j = np.searchsorted(cum, target, side="right") - 1  # cum[j] <= target < cum[j + 1]
    return j + (target - cum[j]) / (cum[j + 1] - cum[j])


@numba.njit(cache=True)
def validate_path(
    mp: int,
    dp: int,
    qs: np.ndarray,
    cum_flange: np.ndarray,
    cum_arm: np.ndarray,
    scene: tuple[np.ndarray, ...],
    rows: tuple[np.ndarray, ...],
    env_cubes: np.ndarray,
    fp: np.ndarray,
    ip: np.ndarray,
) -> tuple[int, int, int, int]:  # pragma: no cover - compiled
    """Conservative advancement along ``qs`` (linear in joint space between waypoints):
    ``(hit1, hit2, waypoint, n_checked)``, the hit pair -1, -1 if the path is clear."""
    safety = fp[F_SAFETY]
    n = qs.shape[0]
    last = float(n - 1)
    q = np.empty(qs.shape[1])

    def at(u: float) -> int:
        i = int(u)
        frac = u - i
        if frac <= 0.0 or i >= n - 1:
            i = min(i, n - 1)
            q[:] = qs[i]
            return i
        q[:] = qs[i] + frac * (qs[i + 1] - qs[i])
        return i + 1

    i = at(0.0)
    h1, h2, c_f, c_a, floor = check_config(mp, dp, q, scene, rows, env_cubes, fp, ip)
    n_checked = 1
    if h1 >= 0:
        return h1, h2, i, n_checked
    u = 0.0
    while u < last:
        # with clearance c here, nothing of a part comes closer than the margin m before any of
        # its points has moved by c - m; at least 2m (2 TOUCH near the table): both ends then
        # keep the margin, and every configuration between is within m of motion of one end
        reach_f = max(c_f - safety, floor)
        reach_a = max(c_a - safety, 2.0 * safety)
        safe = min(_advance(cum_flange, u, reach_f), _advance(cum_arm, u, reach_a))
        # further is safe too when the far end's clearance covers the rest
        far = min(_advance(cum_flange, u, FAR * reach_f), _advance(cum_arm, u, FAR * reach_a))
        if far > safe:
            i = at(far)
            t1, _, t_f, t_a, t_floor = check_config(mp, dp, q, scene, rows, env_cubes, fp, ip)
            n_checked += 1
            if t1 < 0:
                b_f = _cum_at(cum_flange, far) - _cum_at(cum_flange, u)
                b_a = _cum_at(cum_arm, far) - _cum_at(cum_arm, u)
                cover_f = reach_f + max(t_f - safety, 0.0) >= b_f or b_f <= min(floor, t_floor)
                cover_a = reach_a + max(t_a - safety, 0.0) >= b_a or b_a <= 2.0 * safety
                if cover_f and cover_a:
                    u, c_f, c_a, floor = far, t_f, t_a, t_floor
                    continue
        i = at(safe)
        h1, h2, c_f, c_a, floor = check_config(mp, dp, q, scene, rows, env_cubes, fp, ip)
        n_checked += 1
        if h1 >= 0:
            return h1, h2, i, n_checked
        u = safe
    return -1, -1, -1, n_checked
