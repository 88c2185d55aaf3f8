"""Which shapes a movement tries, in which order, before anything moves.

The encoder asks for one shape (r_c, r_L) per movement (design.md §8). The corridor it looks at is
narrower than what the arm sweeps, so a requested shape may collide or leave the arm's reach;
then the next shapes are tried, all validated before execution, each safer than the one before:
first steeper arches at the same height, then higher ones. :func:`fallback_shapes` is that order,
a pure function of the request and of what the policy was trained on.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dmptamp.errors import InputError

if TYPE_CHECKING:
    from dmptamp.shapes.qp import Corridor


@dataclass(frozen=True)
class ShapeCandidate:
    """One shape to try.

    Attributes:
        rc: r_c, inside the trained range.
        rl: r_L, a trained value (any value in the policy's range if it accepts continuous r_L).
        clipped: The r_c asked for lay outside the trained range and was clipped to it.
        source: The shape source whose weights it carries (:data:`SHAPE_SOURCES`; empty
            until a source gives it weights).
    """

    rc: float
    rl: float
    clipped: bool = False
    source: str = ""

    @property
    def inputs(self) -> tuple[float, float]:
        """(r_c, r_L)."""
        return (self.rc, self.rl)


def fallback_shapes(
    rc: float,
    rl: float,
    *,
    trained_rl: Sequence[float],
    rc_range: tuple[float, float],
    rc_step: float = 0.1,
    n_rc_steps: int = 4,
) -> Iterator[ShapeCandidate]:
    """The shapes a movement tries, in order, generated as they are tried.

    The requested shape first, then the same r_c with every steeper trained r_L; then for each
    of ``n_rc_steps`` larger r_c (``rc + k rc_step``), the requested r_L and every steeper one.
    Every r_c is clipped to ``rc_range``; a shape already listed is not repeated.

    Args:
        rc: The requested r_c.
        rl: The requested r_L (a trained value).
        trained_rl: The r_L values the policy knows.
        rc_range: The trained (min, max) r_c.
        rc_step: The increase of r_c per step.
        n_rc_steps: How many larger r_c values are tried.

    Yields:
        :class:`ShapeCandidate` in the order to try them.
    """
    lo, hi = rc_range
    trained = sorted(float(r) for r in trained_rl)
    steeper = [r for r in trained if r > rl + 1e-9]
    seen: set[tuple[float, float]] = set()
    for k in range(n_rc_steps + 1):
        rc_k = rc + k * rc_step
        clipped = rc_k < lo or rc_k > hi
        rc_k = min(max(rc_k, lo), hi)
        for r in (rl, *steeper):
            key = (round(rc_k, 9), round(r, 9))
            if key not in seen:
                seen.add(key)
                yield ShapeCandidate(rc_k, r, clipped)


def nearest_trained(rl: float, trained_rl: Sequence[float]) -> float:
    """The trained r_L nearest ``rl``."""
    return min((float(r) for r in trained_rl), key=lambda r: abs(r - rl))


# ------------------------------------------------------------------------------------- sources
#: The registered shape sources (``--shapes NAME``; design.md §8.6).
SHAPE_SOURCES: tuple[str, ...] = (
    "policy",
    "network",
    "template",
    "template-rl",
    "library",
    "independent",
    "qp",
)

#: Where the fixed templates are taken from the network: its output at r_c = r_L = 0.5 (the
#: middle of the trained ranges; clipped into them).
TEMPLATE_AT = 0.5


class ShapeSource:
    """Where a movement's DMP weights come from: the trained policy and the shape (r_c, r_L)
    asked of it (design.md §8.6).

    ``policy`` (this class): the network followed by the closed-form correction (goal closure and
    height scaling), dmptamp's shapes since the thesis. The other sources keep everything else
    (encoder, fallback order, rollout, IK, checker) and change only the weights.

    Args:
        policy: The trained shape policy (``dmptamp.policy.ShapePolicy``); its DMP rolls the
            weights out.
    """

    name = "policy"
    #: Whether :meth:`candidates` uses the movement's corridor (only ``qp``).
    needs_corridor = False

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    @property
    def trained_rl(self) -> tuple[float, ...]:
        """The r_L values the shapes are defined at."""
        return tuple(self.policy.trained_rl)

    @property
    def rc_range(self) -> tuple[float, float]:
        """The r_c range the shapes are defined over."""
        return tuple(self.policy.rc_range)  # type: ignore[return-value]

    @property
    def continuous_rl(self) -> bool:
        """Whether the policy rolls out any r_L in its range (not only the trained classes)."""
        return bool(getattr(self.policy, "continuous_rl", False))

    def weights(self, shape: ShapeCandidate) -> np.ndarray:
        """The weights (X then Z, shape (2 n_basis,)) of one shape."""
        return np.asarray(self.policy.predict(shape.rc, shape.rl))

    def candidates(
        self,
        rc: float,
        rl: float,
        *,
        start: np.ndarray,
        goal: np.ndarray,
        corridor: Corridor | None,
        rc_step: float,
        n_rc_steps: int,
    ) -> Iterator[tuple[ShapeCandidate, np.ndarray]]:
        """Every shape a movement tries, in order, with its weights: :func:`fallback_shapes` of
        the request, each mapped through :meth:`weights` as it is tried."""
        for shape in fallback_shapes(
            rc,
            rl if self.continuous_rl else nearest_trained(rl, self.trained_rl),
            trained_rl=self.trained_rl,
            rc_range=self.rc_range,
            rc_step=rc_step,
            n_rc_steps=n_rc_steps,
        ):
            yield replace(shape, source=self.name), self.weights(shape)


class NetworkSource(ShapeSource):
    """``network``: the bare network's output, no correction."""

    name = "network"

    def weights(self, shape: ShapeCandidate) -> np.ndarray:
        return np.asarray(self.policy.predict_network(shape.rc, shape.rl))


class TemplateSource(ShapeSource):
    """``template``: one fixed weight vector (the network's output at :data:`TEMPLATE_AT`)
    followed by the correction: what the policy is worth without learning how the shape changes
    with (r_c, r_L). The height is scaled to r_c by any ratio (``ShapePolicy.correct`` with
    ``any_scale``): the policy's own correction scales only moderate changes, as the network is
    close already; a template is not, and holding it to that limit would make it a weak
    reference."""

    name = "template"

    def __init__(self, policy: Any) -> None:
        super().__init__(policy)
        lo, hi = self.rc_range
        self._rc = min(max(TEMPLATE_AT, lo), hi)
        self._fixed = np.asarray(
            policy.predict_network(self._rc, nearest_trained(TEMPLATE_AT, self.trained_rl))
        )

    def _template(self, rl: float) -> np.ndarray:
        return self._fixed

    def weights(self, shape: ShapeCandidate) -> np.ndarray:
        theta = self._template(shape.rl)
        return np.asarray(self.policy.correct(theta, shape.rc, shape.rl, any_scale=True))


class TemplateRlSource(TemplateSource):
    """``template-rl``: one fixed weight vector per trained r_L (the network's output at
    r_c = :data:`TEMPLATE_AT`), then the correction."""

    name = "template-rl"

    def __init__(self, policy: Any) -> None:
        super().__init__(policy)
        self._per_rl = {
            rl: np.asarray(policy.predict_network(self._rc, rl)) for rl in self.trained_rl
        }

    def _template(self, rl: float) -> np.ndarray:
        return self._per_rl[nearest_trained(rl, self.trained_rl)]


class LibrarySource(ShapeSource):
    """``library``: the PI² library's own sample nearest the request (same r_L class, nearest
    measured r_c), as PI² left it: a lookup table in place of the network, no correction.

    Args:
        policy: The policy (for its ranges and DMP).
        rc: Measured r_c of the library's samples, shape (n,).
        rl: Their r_L, shape (n,).
        weights: Their weights (X then Z), shape (n, 2 n_basis).
    """

    name = "library"

    def __init__(self, policy: Any, rc: np.ndarray, rl: np.ndarray, weights: np.ndarray) -> None:
        super().__init__(policy)
        rc, rl, weights = np.asarray(rc, float), np.asarray(rl, float), np.asarray(weights, float)
        if not (rc.ndim == 1 and rc.shape == rl.shape and weights.shape[0] == rc.shape[0] > 0):
            raise ShapeSourceError(
                f"a library needs matching samples: rc {rc.shape}, rl {rl.shape}, "
                f"weights {weights.shape}"
            )
        self._classes = {
            r: (rc[np.abs(rl - r) < 1e-6], weights[np.abs(rl - r) < 1e-6]) for r in self.trained_rl
        }
        empty = [r for r, (c, _) in self._classes.items() if c.size == 0]
        if empty:
            raise ShapeSourceError(f"the library has no samples at r_L = {empty}")

    def weights(self, shape: ShapeCandidate) -> np.ndarray:
        rcs, ws = self._classes[nearest_trained(shape.rl, self.trained_rl)]
        return np.array(ws[int(np.abs(rcs - shape.rc).argmin())])


class QpSource(ShapeSource):
    """``qp``: the heights from one small QP per movement over the whole obstacle profile of
    its corridor (:func:`dmptamp.shapes.qp.qp_heights`), the path along the ground from the
    policy's shape. The request comes first as the QP's shape; if the QP has no solution, or the
    QP's shape fails, the policy's fallback order follows (its own shapes)."""

    name = "qp"
    needs_corridor = True

    def candidates(
        self,
        rc: float,
        rl: float,
        *,
        start: np.ndarray,
        goal: np.ndarray,
        corridor: Corridor | None,
        rc_step: float,
        n_rc_steps: int,
    ) -> Iterator[tuple[ShapeCandidate, np.ndarray]]:
        from dmptamp.shapes.qp import qp_heights

        policy = ShapeSource(self.policy)
        chain = policy.candidates(
            rc,
            rl,
            start=start,
            goal=goal,
            corridor=corridor,
            rc_step=rc_step,
            n_rc_steps=n_rc_steps,
        )
        first, theta = next(chain)
        if corridor is not None:
            full = self.policy.full_weights(theta)
            heights = qp_heights(
                self.policy.dmp, full, self.policy.demo_ends, start, goal, corridor
            )
            if heights is not None:
                nb = full.shape[1]
                yield replace(first, source=self.name), np.concatenate([theta[:nb], heights])
        yield first, theta
        yield from chain


class IndependentSource(ShapeSource):
    """``independent``: the policy (network + correction) trained on independent samples (many
    short PI² runs to continuous targets) instead of the ten runs' dependent updates."""

    name = "independent"


class ShapeSourceError(InputError):
    """An unknown shape source, or one that cannot be built."""


def make_shape_source(
    name: str, policy: Any, *, policy_dir: str | Path | None = None
) -> ShapeSource:
    """The shape source ``name`` (one of :data:`SHAPE_SOURCES`) for ``policy``.

    Args:
        name: The source.
        policy: The trained policy (``dmptamp.policy.ShapePolicy``).
        policy_dir: Where ``policy`` was loaded from: ``library`` reads the PI² samples it was
            trained on there (``dataset.npz``). None: the default policy's cache directory.

    ``independent`` is the default policy trained on independent samples (trained into the
    cache the first time).

    Raises:
        ShapeSourceError: ``name`` is not registered.
    """
    simple: dict[str, type[ShapeSource]] = {
        "policy": ShapeSource,
        "network": NetworkSource,
        "template": TemplateSource,
        "template-rl": TemplateRlSource,
        "qp": QpSource,
    }
    if name in simple:
        return simple[name](policy)
    if name == "library":
        from dmptamp.policy.default import default_dataset
        from dmptamp.policy.training import read_dataset

        data = (
            default_dataset(policy.formulation) if policy_dir is None else read_dataset(policy_dir)
        )
        return LibrarySource(policy, data.rc, data.rl, data.weights)
    if name == "independent":
        from dmptamp.policy.default import default_policy

        return IndependentSource(default_policy(policy.formulation, data="independent"))
    raise ShapeSourceError(f"unknown shape source {name!r}; valid: {', '.join(SHAPE_SOURCES)}")
