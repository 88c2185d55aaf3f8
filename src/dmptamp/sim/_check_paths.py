"""The collision checker's compiled path validation (private to :mod:`dmptamp.sim`).

Conservative advancement along a joint path, linear in joint space between waypoints
(:func:`validate_path`), by the cumulative sweep bounds of its two parts (:func:`path_cums`,
:func:`step_cums`: the flange-rigid bodies and the whole robot), each configuration checked by
:func:`~dmptamp.sim._check_kernels.check_config`; the rules are those of
:mod:`dmptamp.sim._check_kernels`.
"""

from __future__ import annotations

import numba
import numpy as np

from dmptamp.sim._check_kernels import F_EXT, F_RHO, F_SAFETY, F_TCP, FAR, Scene, check_config
from dmptamp.sim.sweep import sweep_from_trig


@numba.njit(cache=True, error_model="numpy")
def _cum_at(cum: np.ndarray, u: float) -> float:  # pragma: no cover - compiled
    """The piecewise-linear cumulative bound ``cum`` (cum[i] at waypoint i) at parameter u."""
    i = min(int(u), cum.shape[0] - 2)
    return cum[i] + (u - i) * (cum[i + 1] - cum[i])


@numba.njit(cache=True, error_model="numpy")
def _advance(cum: np.ndarray, u: float, dist: float) -> float:  # pragma: no cover - compiled
    """The path parameter ``dist`` further than ``u`` along ``cum``."""
    target = _cum_at(cum, u) + dist
    last = cum.shape[0] - 1
    if target >= cum[last]:
        return float(last)
    j = np.searchsorted(cum, target, side="right") - 1  # cum[j] <= target < cum[j + 1]
    return j + (target - cum[j]) / (cum[j + 1] - cum[j])


@numba.njit(cache=True, error_model="numpy")
def _at(qs: np.ndarray, u: float, q: np.ndarray) -> int:  # pragma: no cover - compiled
    """The configuration at path parameter ``u`` (linear between waypoints) into ``q``; the
    waypoint index reported for it."""
    n = qs.shape[0]
    i = int(u)
    frac = u - i
    if frac <= 0.0 or i >= n - 1:
        i = min(i, n - 1)
        q[:] = qs[i]
        return i
    for j in range(qs.shape[1]):
        q[j] = qs[i, j] + frac * (qs[i + 1, j] - qs[i, j])
    return i + 1


@numba.njit(cache=True, error_model="numpy")
def validate_path(
    s: Scene, qs: np.ndarray, cum_flange: np.ndarray, cum_arm: np.ndarray
) -> tuple[int, int, int, int]:  # pragma: no cover - compiled
    """Conservative advancement along ``qs`` (linear in joint space between waypoints):
    ``(hit1, hit2, waypoint, n_checked)``, the hit pair -1, -1 if the path is clear."""
    safety = s.fh[F_SAFETY]
    last = float(qs.shape[0] - 1)
    q = np.empty(qs.shape[1])
    i = _at(qs, 0.0, q)
    h1, h2, c_f, c_a, floor = check_config(s, q, False)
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
            i = _at(qs, far, q)
            t1, _, t_f, t_a, t_floor = check_config(s, q, False)
            n_checked += 1
            if t1 < 0:
                b_f = _cum_at(cum_flange, far) - _cum_at(cum_flange, u)
                b_a = _cum_at(cum_arm, far) - _cum_at(cum_arm, u)
                cover_f = reach_f + max(t_f - safety, 0.0) >= b_f or b_f <= min(floor, t_floor)
                cover_a = reach_a + max(t_a - safety, 0.0) >= b_a or b_a <= 2.0 * safety
                if cover_f and cover_a:
                    u, c_f, c_a, floor = far, t_f, t_a, t_floor
                    continue
        i = _at(qs, safe, q)
        h1, h2, c_f, c_a, floor = check_config(s, q, False)
        n_checked += 1
        if h1 >= 0:
            return h1, h2, i, n_checked
        u = safe
    return -1, -1, -1, n_checked


@numba.njit(cache=True, error_model="numpy")
def path_cums(
    s: Scene, qs: np.ndarray, trig: np.ndarray, extent: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Cumulative sweep bounds of the flange-rigid part and of the whole robot at every
    waypoint (:func:`~dmptamp.sim.sweep.sweep_from_trig`, the flange bodies' extent of the
    context), shape (n,) each [m]."""
    whole, rigid = sweep_from_trig(
        qs, trig, s.fh[F_TCP : F_TCP + 3], extent, s.fh[F_RHO], s.fh[F_EXT]
    )
    n = qs.shape[0]
    cum_f, cum_a = np.empty(n), np.empty(n)
    cum_f[0], cum_a[0] = 0.0, 0.0
    for i in range(n - 1):
        cum_a[i + 1] = cum_a[i] + whole[i]
        cum_f[i + 1] = cum_f[i] + min(whole[i], rigid[i])
    return cum_f, cum_a


@numba.njit(cache=True, error_model="numpy")
def step_cums(s: Scene, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """:func:`path_cums` from per-step bounds (:func:`~dmptamp.sim.sweep.step_bounds`:
    the whole-robot bound and the flange-rigid bound's terms, shape (n - 1, 4))."""
    rho, ext = s.fh[F_RHO], s.fh[F_EXT]
    n = steps.shape[0] + 1
    cum_f, cum_a = np.empty(n), np.empty(n)
    cum_f[0], cum_a[0] = 0.0, 0.0
    for i in range(n - 1):
        whole = steps[i, 0]
        rigid = steps[i, 1] + steps[i, 2] * rho + steps[i, 3] * ext
        cum_a[i + 1] = cum_a[i] + whole
        cum_f[i + 1] = cum_f[i] + min(whole, rigid)
    return cum_f, cum_a
