"""The shape policy: (r_c, r_L) → forcing weights → a DMP trajectory between any start and goal.

Prediction is plain numpy (the exported network), optionally followed by the exact calibration of
:class:`~dmptamp.policy.config.PolicyConfig` (``calibrate``). A policy is stored as two files:
``policy.npz`` (arrays) and ``policy.json`` (format version, formulation, DMP config, trained r_L,
r_L and r_c ranges, whether continuous r_L is allowed, the NPZ's SHA-256).
:meth:`ShapePolicy.load` rejects any defect with :class:`~dmptamp.errors.ArtifactError`.

Format versions: 1 (dmptamp before the continuous-r_L option) lacks ``rl_range`` and
``continuous_rl``; version 2 adds them. A version-1 file is refused with a message saying to
retrain (the cached default policy retrains by itself).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from dmptamp import __version__
from dmptamp.config import from_dict, to_dict
from dmptamp.dmp import (
    DMP,
    MIN_HORIZONTAL_DISTANCE,
    DMPConfig,
    Trajectory,
    demo_endpoints,
    height_shear,
    minimum_jerk_demo,
    roto_dilatation,
    shear_positions,
)
from dmptamp.errors import ArtifactError, DmpTampError, InputError, PolicyError
from dmptamp.io import (
    atomic_write_bytes,
    npz_bytes,
    read_json,
    read_npz,
    sha256_bytes,
    to_json,
    write_json,
)
from dmptamp.policy.network import NetworkWeights
from dmptamp.shapes.geometry import checkpoint_boundaries, checkpoint_fractions

FORMAT_VERSION = 2
ARTIFACT_KIND = "dmptamp.shape_policy"
POLICY_JSON = "policy.json"
POLICY_NPZ = "policy.npz"
_NET_KEYS = ("w1", "b1", "w2", "b2", "x_min", "x_max", "y_min", "y_max")


class InferenceArrays(NamedTuple):
    """:meth:`ShapePolicy.predict` and :meth:`ShapePolicy.rollout_positions` as plain arrays.

    For a compiled caller that evaluates the policy without Python in between (the simulator's
    per-movement path, ``dmptamp.sim.movement``); a test checks that it reproduces the two
    methods. The network is y = act(x A + a) B + b with the min-max scalings folded in; the
    calibration and the rollout are the fixed linear maps of :class:`ShapePolicy`.

    Attributes:
        hidden_w: A, shape (2, n_hidden).
        hidden_b: a, shape (n_hidden,).
        out_w: B, shape (n_hidden, 2 n_basis).
        out_b: b, shape (2 n_basis,).
        activation: The hidden activation's name.
        calibrate: Whether the calibration follows the network.
        x_base: The demonstration's along-path positions at θ_X = 0 after the goal closure,
            shape (n_steps,) [m].
        proj_gt: θ_X ↦ along-path positions after the closure, shape (n_basis, n_steps).
        proj_g: θ_Z ↦ heights after the closure, shape (n_steps, n_basis).
        proj_block: The goal closure of θ, shape (2 n_basis, 2 n_basis).
        shift: Its constant part, shape (2 n_basis,).
        trained_rl: The trained r_L, shape (n_rl,).
        checkpoints: Each trained r_L's two checkpoints along the demonstration, (n_rl, 2) [m].
        demo_length: The demonstration's length [m].
        position_map: Positions = this @ [y0; g; θ Mᵀ], shape (n_steps, n_basis + 2).
        lateral: The demonstration's lateral weights, shape (n_basis,).
        demo_start: The demonstration's start, shape (3,) [m].
        demo_goal: Its goal, shape (3,) [m].
        rc_range: The trained (min, max) r_c, shape (2,).
    """

    hidden_w: np.ndarray
    hidden_b: np.ndarray
    out_w: np.ndarray
    out_b: np.ndarray
    activation: str
    calibrate: bool
    x_base: np.ndarray
    proj_gt: np.ndarray
    proj_g: np.ndarray
    proj_block: np.ndarray
    shift: np.ndarray
    trained_rl: np.ndarray
    checkpoints: np.ndarray
    demo_length: float
    position_map: np.ndarray
    lateral: np.ndarray
    demo_start: np.ndarray
    demo_goal: np.ndarray
    rc_range: np.ndarray


class PolicyInputError(PolicyError, InputError):
    """An invalid request to the policy (r_c out of range, untrained r_L, start == goal)."""


_META_CHECKSUM = "metadata_sha256"


def _metadata_sha256(meta: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``meta`` without its own checksum entry."""
    body = {k: v for k, v in meta.items() if k != _META_CHECKSUM}
    return sha256_bytes(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())


class ShapePolicy:
    """The learned map (r_c, r_L) → 20 forcing weights (10 along X, then 10 along Z).

    Args:
        network: Exported network weights.
        dmp_config: DMP the weights belong to (formulation included).
        demo_weights: The demonstration's fitted weights, shape (3, n_basis); its lateral row is
            used as is.
        trained_rl: The r_L values the network was trained on.
        rc_range: The (min, max) measured r_c of the training samples.
        calibrate: Apply the exact goal and height calibration after the network.
        metadata: Extra plain data kept in ``policy.json`` (seed, config, figures).
        continuous_rl: Accept any r_L inside ``rl_range`` in :meth:`rollout` and :meth:`path`
            (checkpoints on the continuous extension); False: only the trained classes.
        rl_range: The (min, max) r_L the network was trained over (default: the trained
            classes' span); :meth:`predict` accepts r_L inside it.
    """

    def __init__(
        self,
        network: NetworkWeights,
        dmp_config: DMPConfig,
        demo_weights: np.ndarray,
        trained_rl: tuple[float, ...],
        rc_range: tuple[float, float],
        calibrate: bool = True,
        metadata: dict[str, Any] | None = None,
        continuous_rl: bool = False,
        rl_range: tuple[float, float] | None = None,
    ) -> None:
        self.network = network
        self.dmp_config = dmp_config
        self.dmp = DMP(dmp_config)
        nb = self.dmp.n_basis
        if demo_weights.shape != (3, nb):
            raise PolicyError(f"demo_weights must have shape (3, {nb}), got {demo_weights.shape}")
        if network.w2.shape[1] != 2 * nb or network.w1.shape[0] != 2:
            raise PolicyError(
                f"network maps {network.w1.shape[0]} -> {network.w2.shape[1]} values; "
                f"the DMP needs 2 -> {2 * nb}"
            )
        self.demo_weights = np.array(demo_weights, float)
        self.trained_rl = tuple(float(r) for r in trained_rl)
        if not self.trained_rl:
            raise PolicyError("a policy needs at least one trained r_L")
        for rl in self.trained_rl:
            checkpoint_boundaries(rl)  # a valid class, else ShapeInputError
        self.rc_range = (float(rc_range[0]), float(rc_range[1]))
        if not (math.isfinite(self.rc_range[0]) and self.rc_range[0] < self.rc_range[1] < math.inf):
            raise PolicyError(f"rc_range must be finite with min < max, got {self.rc_range}")
        if not isinstance(calibrate, bool):
            raise PolicyError(f"calibrate must be true or false, got {calibrate!r}")
        if not isinstance(continuous_rl, bool):
            raise PolicyError(f"continuous_rl must be true or false, got {continuous_rl!r}")
        if rl_range is None:
            rl_range = (min(self.trained_rl), max(self.trained_rl))
        self.rl_range = (float(rl_range[0]), float(rl_range[1]))
        lo_rl, hi_rl = self.rl_range
        if not (0.1 - 1e-9 <= lo_rl <= hi_rl <= 1.0 + 1e-9):
            raise PolicyError(f"rl_range must lie in [0.1, 1] with min <= max, got {rl_range}")
        if any(not lo_rl - 1e-9 <= r <= hi_rl + 1e-9 for r in self.trained_rl):
            raise PolicyError(f"trained r_L {self.trained_rl} outside rl_range {self.rl_range}")
        self.calibrate = calibrate
        self.continuous_rl = continuous_rl
        self.metadata = dict(metadata or {})
        self._demo_start, self._demo_goal = demo_endpoints(dmp_config)
        # Precomputed pieces of the linear map used by the calibration (demo geometry):
        # x = b l + G θ_X, z = G θ_Z, y_T = b_N l + c·θ. The goal closure θ ← P θ + q (the
        # minimum-norm change that zeroes the end error) is folded into the maps, so the
        # calibration costs three mat-vecs.
        # The norm is that of PI²'s exploration (weights scaled by the DMP's exploration
        # scales; plain Euclidean for ``thesis``), so the closure moves the forcing, not
        # whichever weight happens to be cheapest.
        lm = self.dmp.linear_map
        length = dmp_config.demo_length
        end = lm.g_y[-1]
        metric = self.dmp.exploration_scales() ** 2
        direction = metric * end / float(end @ (metric * end))
        proj = np.eye(nb) - np.outer(direction, end)
        self._shift_x = direction * (length - lm.b_y[-1] * length)
        gt = lm.g_y.T  # (n_basis, n_steps)
        self._proj_gt = np.ascontiguousarray(proj.T @ gt)  # θ ↦ trajectory after the closure
        self._proj_g = np.ascontiguousarray(self._proj_gt.T)  # (n_steps, n_basis)
        self._x_base = lm.b_y * length + self._shift_x @ gt
        self._proj_block = np.zeros((2 * nb, 2 * nb))
        self._proj_block[:nb, :nb] = proj
        self._proj_block[nb:, nb:] = proj
        self._shift = np.concatenate([self._shift_x, np.zeros(nb)])
        self._checkpoints = {
            rl: np.array(checkpoint_fractions(rl))[:, None] * length for rl in self.trained_rl
        }

    @property
    def formulation(self) -> str:
        """The DMP formulation name."""
        return self.dmp_config.formulation

    @property
    def n_basis(self) -> int:
        """Basis functions per dimension."""
        return self.dmp.n_basis

    # -- prediction ------------------------------------------------------------------------
    def _check_rc(self, rc: float) -> None:
        lo, hi = self.rc_range
        if not (math.isfinite(rc) and lo <= rc <= hi):
            raise PolicyInputError(f"r_c {rc} is outside the trained range [{lo:.3f}, {hi:.3f}]")

    def _check_rl(self, rl: float, *, trained_only: bool) -> float:
        if trained_only and not self.continuous_rl:
            for r in self.trained_rl:
                if abs(r - rl) < 1e-6:
                    return r
            valid = ", ".join(f"{r:g}" for r in self.trained_rl)
            raise PolicyInputError(f"r_L {rl} is not a trained value; trained: {valid}")
        lo, hi = self.rl_range
        if not (math.isfinite(rl) and lo - 1e-9 <= rl <= hi + 1e-9):
            raise PolicyInputError(f"r_L {rl} is outside the trained range [{lo:g}, {hi:g}]")
        for r in self.trained_rl:  # a trained class keeps its exact checkpoints
            if abs(r - rl) < 1e-6:
                return r
        return float(rl)

    def predict_network(self, rc: float, rl: float) -> np.ndarray:
        """The bare network output for (r_c, r_L), shape (2 n_basis,) (no calibration)."""
        self._check_rc(float(rc))
        rl = self._check_rl(float(rl), trained_only=False)
        out: np.ndarray = self.network.predict(np.array([float(rc), rl]))
        return out

    def _calibrated(
        self, theta: np.ndarray, rc: float, rl: float, *, any_scale: bool = False
    ) -> np.ndarray:
        """Exact goal closure (minimum-norm) and height scaling on the demonstration geometry
        (by any ratio with ``any_scale``, else only moderate ones)."""
        nb = self.n_basis
        length = self.dmp_config.demo_length
        checkpoints = self._checkpoints.get(rl)
        if checkpoints is None:
            checkpoints = np.array(checkpoint_fractions(rl, exact=False))[:, None] * length
        xs = self._x_base + theta[:nb] @ self._proj_gt
        idx = np.abs(xs - checkpoints).argmin(axis=1)
        height = min((self._proj_g[idx] @ theta[nb:]).tolist())
        out: np.ndarray = self._proj_block @ theta + self._shift
        target = rc * length
        # z is linear in θ_Z (start and goal at height 0), so scaling θ_Z scales H exactly;
        # only done where both heights are clearly positive and (unless any_scale) the change
        # is moderate: the network is close already, a larger change means something else is off
        moderate = any_scale or 0.5 < target / max(height, 1e-12) < 2.0
        if height > 0.02 * length and target > 0.02 * length and moderate:
            out[nb:] *= target / height
        return out

    def correct(
        self, theta: np.ndarray, rc: float, rl: float, *, any_scale: bool = False
    ) -> np.ndarray:
        """The closed-form correction of any weights θ (2 n_basis,) for (r_c, r_L): the exact
        goal closure (minimum-norm) and the height scaling to r_c on the demonstration geometry
        (what :meth:`predict` applies to the network's output, which scales only by ratios in
        (0.5, 2); ``any_scale`` scales by any ratio, for weights not made for (r_c, r_L))."""
        self._check_rc(float(rc))
        return self._calibrated(np.asarray(theta, float), float(rc), float(rl), any_scale=any_scale)

    @property
    def demo_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """The demonstration's start and goal, shape (3,) each [m] (what the shapes are
        roto-dilated from)."""
        return self._demo_start, self._demo_goal

    def _predict_rl(self, rc: float, rl: float) -> np.ndarray:
        theta: np.ndarray = self.network.predict(np.array([rc, rl]))
        return self._calibrated(theta, rc, rl) if self.calibrate else theta

    def predict(self, rc: float, rl: float) -> np.ndarray:
        """Forcing weights for (r_c, r_L): 10 along X then 10 along Z, shape (2 n_basis,).

        r_L may lie anywhere in :attr:`rl_range` (between trained values: to study
        interpolation); :meth:`rollout` requires a trained one unless :attr:`continuous_rl`.
        """
        self._check_rc(float(rc))
        return self._predict_rl(float(rc), self._check_rl(float(rl), trained_only=False))

    def inference_arrays(self) -> InferenceArrays:
        """:meth:`predict` and :meth:`rollout_positions` as plain arrays
        (:class:`InferenceArrays`), built once."""
        cached: InferenceArrays | None = getattr(self, "_inference", None)
        if cached is not None:
            return cached
        net = self.network
        # the network's min-max scalings folded into its layers, as NetworkWeights does
        in_scale = 2.0 / (net.x_max - net.x_min)
        out_scale = 0.5 * (net.y_max - net.y_min)
        lm = self.dmp.linear_map
        length = self.dmp_config.demo_length
        c = np.ascontiguousarray
        out = InferenceArrays(
            hidden_w=c(net.w1 * in_scale[:, None]),
            hidden_b=c(net.b1 - (net.x_min * in_scale + 1.0) @ net.w1),
            out_w=c(net.w2 * out_scale[None, :]),
            out_b=c((net.b2 + 1.0) * out_scale + net.y_min),
            activation=net.activation,
            calibrate=self.calibrate,
            x_base=c(self._x_base),
            proj_gt=self._proj_gt,
            proj_g=self._proj_g,
            proj_block=c(self._proj_block),
            shift=c(self._shift),
            trained_rl=np.array(self.trained_rl),
            checkpoints=c(np.stack([self._checkpoints[r][:, 0] for r in self.trained_rl])),
            demo_length=float(length),
            position_map=c(np.column_stack([lm.a_y, lm.b_y, lm.g_y])),
            lateral=c(self.demo_weights[1]),
            demo_start=np.asarray(self._demo_start, float).copy(),
            demo_goal=np.asarray(self._demo_goal, float).copy(),
            rc_range=np.array(self.rc_range),
        )
        for arr in out:
            if isinstance(arr, np.ndarray):
                arr.flags.writeable = False
        self._inference = out
        return out

    def full_weights(self, theta: np.ndarray) -> np.ndarray:
        """The (3, n_basis) weight matrix: X and Z from ``theta``, lateral from the demo."""
        nb = self.n_basis
        out = np.empty((3, nb))
        out[0] = theta[:nb]
        out[1] = self.demo_weights[1]
        out[2] = theta[nb:]
        return out

    def rollout(
        self,
        rc: float,
        rl: float,
        start: np.ndarray,
        goal: np.ndarray,
        *,
        theta: np.ndarray | None = None,
    ) -> Trajectory:
        """The trajectory for (r_c, r_L) from ``start`` to ``goal`` in world coordinates.

        The forcing term learned on the demonstration (along +X) is roto-dilated to the
        horizontal start → goal direction and length; Z is up. Start and goal may differ in
        height: the DMP is rolled out to the goal at the start's height and sheared onto the
        real goal (:func:`~dmptamp.dmp.height_shear`), so the arch keeps its height over the
        start/goal plane and r_c, r_L keep their meaning.

        Args:
            rc: Requested r_c, inside :attr:`rc_range`.
            rl: Requested r_L, one of :attr:`trained_rl` (any value in :attr:`rl_range` if
                :attr:`continuous_rl`).
            start: Start, shape (3,) [m].
            goal: Goal, shape (3,) [m].
            theta: The weights :meth:`predict` gave for (r_c, r_L), if already at hand.

        Returns:
            Trajectory with ys of shape (n_steps, 3) [m].

        Raises:
            PolicyInputError: r_c out of range, r_L not accepted, or start == goal
                horizontally.
        """
        start, goal, weights, rotation = self._prepare(rc, rl, start, goal, theta)
        if goal[2] == start[2]:
            return self.dmp.rollout(start, goal, weights, rotation)
        level = np.array([goal[0], goal[1], start[2]])
        return height_shear(self.dmp.rollout(start, level, weights, rotation), start, goal)

    def rollout_positions(
        self,
        rc: float,
        rl: float,
        start: np.ndarray,
        goal: np.ndarray,
        *,
        theta: np.ndarray | None = None,
    ) -> np.ndarray:
        """The waypoints of :meth:`rollout` alone, shape (n_steps, 3) [m] (no velocities or
        accelerations: a third of the work). Same arguments and errors."""
        start, goal, weights, rotation = self._prepare(rc, rl, start, goal, theta)
        if goal[2] == start[2]:
            return self.dmp.positions(start, goal, weights, rotation)
        level = np.array([goal[0], goal[1], start[2]])
        return shear_positions(self.dmp.positions(start, level, weights, rotation), start, goal)

    def _prepare(
        self, rc: float, rl: float, start: np.ndarray, goal: np.ndarray, theta: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Checked start and goal, the full weight matrix and the roto-dilatation."""
        rc = float(rc)
        self._check_rc(rc)
        rl = self._check_rl(float(rl), trained_only=True)
        start = np.asarray(start, float)
        goal = np.asarray(goal, float)
        if start.shape != (3,) or goal.shape != (3,):
            raise PolicyInputError(f"start and goal must have shape (3,), got {start.shape}")
        if not (np.isfinite(start).all() and np.isfinite(goal).all()):
            raise PolicyInputError("start and goal must be finite")
        if math.hypot(goal[0] - start[0], goal[1] - start[1]) < MIN_HORIZONTAL_DISTANCE:
            raise PolicyInputError(
                f"start {start.tolist()} and goal {goal.tolist()} coincide horizontally; "
                "a shape needs a horizontal start -> goal distance"
            )
        if theta is None:
            theta = self._predict_rl(rc, rl)
        elif np.shape(theta) != (2 * self.n_basis,):
            want = (2 * self.n_basis,)
            raise PolicyInputError(f"theta must have shape {want}, got {np.shape(theta)}")
        rotation = roto_dilatation(start, goal, self._demo_start, self._demo_goal)
        return start, goal, self.full_weights(theta), rotation

    # -- artifact --------------------------------------------------------------------------
    def save(self, directory: str | Path) -> None:
        """Write ``policy.npz`` and ``policy.json`` into ``directory`` (each atomically)."""
        directory = Path(directory)
        arrays = self.network.to_arrays()
        arrays["demo_weights"] = self.demo_weights
        data = npz_bytes(arrays)
        atomic_write_bytes(directory / POLICY_NPZ, data)
        meta = {
            "kind": ARTIFACT_KIND,
            "format_version": FORMAT_VERSION,
            "dmptamp_version": __version__,
            "formulation": self.formulation,
            "dmp": to_dict(self.dmp_config),
            "activation": self.network.activation,
            "hidden_units": int(self.network.w1.shape[1]),
            "n_outputs": int(self.network.w2.shape[1]),
            "trained_rl": list(self.trained_rl),
            "rl_range": list(self.rl_range),
            "rc_range": list(self.rc_range),
            "calibrate": self.calibrate,
            "continuous_rl": self.continuous_rl,
            "npz_sha256": sha256_bytes(data),
            "metadata": self.metadata,
        }
        meta = json.loads(to_json(meta))  # plain JSON values, exactly as they will be read back
        meta[_META_CHECKSUM] = _metadata_sha256(meta)
        write_json(directory / POLICY_JSON, meta)

    @classmethod
    def load(cls, directory: str | Path, formulation: str | None = None) -> ShapePolicy:
        """Load a saved policy, checking version, checksum, shapes and DMP consistency.

        Args:
            directory: Directory holding ``policy.json`` and ``policy.npz``.
            formulation: If given, the formulation the policy must belong to.

        Raises:
            ArtifactError: Missing, corrupted, truncated, wrong-version or mismatched files.
        """
        directory = Path(directory)
        if not directory.is_dir():
            raise ArtifactError(f"{directory}: no policy directory (run 'dmptamp train' first)")
        meta = read_json(directory / POLICY_JSON)
        where = directory / POLICY_JSON
        if not isinstance(meta, dict) or meta.get("kind") != ARTIFACT_KIND:
            raise ArtifactError(f"{where}: not a dmptamp shape-policy file")
        version = meta.get("format_version")
        if version != FORMAT_VERSION:
            hint = (
                "; it was written by an older dmptamp: retrain it with 'dmptamp train' "
                "(the cached default policy is retrained automatically)"
                if isinstance(version, int)
                and not isinstance(version, bool)
                and version < FORMAT_VERSION
                else ""
            )
            raise ArtifactError(
                f"{where}: format version {version!r}, "
                f"this dmptamp reads version {FORMAT_VERSION}{hint}"
            )
        npz_path = directory / POLICY_NPZ
        try:
            data = npz_path.read_bytes()
        except FileNotFoundError:
            raise ArtifactError(f"{npz_path}: file not found") from None
        if sha256_bytes(data) != meta.get("npz_sha256"):
            raise ArtifactError(f"{npz_path}: checksum does not match {POLICY_JSON} (corrupted?)")
        arrays = read_npz(npz_path)
        missing = [k for k in (*_NET_KEYS, "demo_weights") if k not in arrays]
        if missing:
            raise ArtifactError(f"{npz_path}: missing arrays {', '.join(missing)}")
        try:
            dmp_config = from_dict(DMPConfig, meta["dmp"], where=f"{where}:dmp")
            if meta["formulation"] != dmp_config.formulation:
                raise ArtifactError(f"{where}: formulation and dmp.formulation disagree")
            if formulation is not None and dmp_config.formulation != formulation:
                raise ArtifactError(
                    f"{where}: policy is for formulation {dmp_config.formulation!r}, "
                    f"expected {formulation!r}"
                )
            network = NetworkWeights(
                **{k: np.asarray(arrays[k], float) for k in _NET_KEYS},
                activation=str(meta["activation"]),
            )
            policy = cls(
                network,
                dmp_config,
                np.asarray(arrays["demo_weights"], float),
                tuple(float(r) for r in meta["trained_rl"]),
                (float(meta["rc_range"][0]), float(meta["rc_range"][1])),
                calibrate=meta["calibrate"],
                metadata=dict(meta.get("metadata", {})),
                continuous_rl=meta["continuous_rl"],
                rl_range=(float(meta["rl_range"][0]), float(meta["rl_range"][1])),
            )
        except ArtifactError:
            raise
        except (DmpTampError, KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise ArtifactError(f"{where}: inconsistent policy artifact ({exc})") from None
        # The stored demonstration fit must be the one this DMP configuration produces.
        expected = policy.dmp.fit(minimum_jerk_demo(dmp_config))
        if not np.allclose(expected, policy.demo_weights, rtol=1e-9, atol=1e-9):
            raise ArtifactError(
                f"{npz_path}: demonstration weights do not match the stored DMP configuration"
            )
        for name, arr in arrays.items():
            if not np.isfinite(arr).all():
                raise ArtifactError(f"{npz_path}: array {name} holds non-finite values")
        # Last, so that the checks above can name a specific defect: any other edit of the
        # metadata (e.g. a changed r_c range) is caught here.
        if meta.get(_META_CHECKSUM) != _metadata_sha256(meta):
            raise ArtifactError(f"{where}: metadata checksum does not match (edited or corrupted?)")
        return policy
