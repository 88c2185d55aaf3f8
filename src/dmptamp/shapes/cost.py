"""The PI² cost of the shape library (SPEC §6), batched over rollouts.

S = −H + w_g ‖g − y_T‖ + S_scope with
S_scope = −Σ_t min(0, m + x_t − x0) − Σ_t min(0, m + g_x − x_t),
on the demonstration geometry (start at the origin, goal at (l, 0, 0), along +X, Z up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.shapes.geometry import heights_at


@dataclass(frozen=True)
class CostTerms:
    """Cost and its parts for a batch of rollouts (each array has the batch shape).

    Attributes:
        cost: S.
        height: H = min of the heights at the two checkpoints [m].
        goal_error: ‖g − y_T‖ [m].
        scope: S_scope [m].
    """

    cost: np.ndarray
    height: np.ndarray
    goal_error: np.ndarray
    scope: np.ndarray


def shape_cost(
    xs: np.ndarray,
    zs: np.ndarray,
    lateral_end: float,
    length: float,
    checkpoints: np.ndarray,
    goal_weight: float = 10.0,
    scope_margin: float = 0.001,
) -> CostTerms:
    """Cost of rollouts on the demonstration geometry.

    Args:
        xs: Along-path positions, shape (..., n_steps) [m] (start 0, goal ``length``).
        zs: Heights, shape (..., n_steps) [m].
        lateral_end: Final lateral position y_T (the same for every rollout) [m].
        length: Demonstration length l [m].
        checkpoints: Checkpoints p₁, p₂ [m], shape (2,) or broadcastable (..., 2).
        goal_weight: w_g (thesis: 10).
        scope_margin: m (thesis: 0.001 m).

    Returns:
        The cost terms.
    """
    height = heights_at(xs, zs, np.asarray(checkpoints, float)).min(axis=-1)
    goal_error = np.sqrt((length - xs[..., -1]) ** 2 + lateral_end**2 + zs[..., -1] ** 2)
    scope = -np.minimum(0.0, scope_margin + xs).sum(axis=-1) - np.minimum(
        0.0, scope_margin + length - xs
    ).sum(axis=-1)
    cost = -height + goal_weight * goal_error + scope
    return CostTerms(cost=cost, height=height, goal_error=goal_error, scope=scope)
