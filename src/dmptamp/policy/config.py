"""The shape policy's settings and the whole training configuration (one frozen tree).

``TrainConfig`` has the sections ``dmp``, ``pi2``, ``library`` and ``policy``; a TOML file
(``--config``) or ``--set section.key=value`` overrides any of them through
:func:`dmptamp.config.load_config`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dmptamp.dmp.config import DMPConfig
from dmptamp.errors import ConfigError
from dmptamp.improve.config import PI2Config
from dmptamp.shapes.config import LibraryConfig

ACTIVATIONS = ("tanh", "relu", "logistic", "identity")


@dataclass(frozen=True)
class PolicyConfig:
    """The network (thesis: fitnet, 2 → 50 tanh → 20 linear, min-max scaling to [−1, 1]).

    Attributes:
        hidden_units: Units of the single hidden layer (thesis: 50).
        activation: Hidden activation (thesis: tanh).
        solver: scikit-learn solver (``"adam"`` or ``"lbfgs"``; the thesis's Levenberg–Marquardt
            is not offered by scikit-learn).
        max_iter: Epochs (adam) or iterations (lbfgs) in all. The thesis's LM ran at most 40
            epochs. With ``ridge_output`` 10 epochs of 18 minibatches (≈ 0.1 s); the held-out
            figures are the same from 1 to 100 epochs (docs/shapes.md §4). The solver alone
            needs 250 (≈ 2.7 s) for a worse fit.
        learning_rate: Adam's initial step.
        batch_size: Adam's minibatch size.
        alpha: L2 penalty.
        ridge_output: Solve the output layer in closed form (ridge, the exact minimiser of the
            solver's own objective over that layer) on the initialised network as a warm start,
            and again on the trained hidden layer at the end (see
            :func:`~dmptamp.policy.network.fit_network`). False: the solver alone.
        samples_per_run: Thin every run to this many evenly spaced samples (thesis: 882, the
            shortest run's length, so every r_L weighs the same); 0 keeps every sample.
        calibrate: Correct the network's weights at prediction time: a minimum-norm change of the
            X and Z weights that closes the goal exactly, then a scaling of the Z weights that
            makes the measured r_c equal the requested one (DMP is linear in θ_Z, so this is
            exact). False gives the bare network as the thesis used it.
    """

    hidden_units: int = 50
    activation: str = "tanh"
    solver: str = "adam"
    max_iter: int = 10
    learning_rate: float = 3e-3
    batch_size: int = 500
    alpha: float = 1e-4
    ridge_output: bool = True
    samples_per_run: int = 882
    calibrate: bool = True

    def validate(self) -> None:
        """Raise :class:`ConfigError` for values outside their valid range."""
        if self.hidden_units < 1:
            raise ConfigError(f"policy.hidden_units must be >= 1, got {self.hidden_units}")
        if self.activation not in ACTIVATIONS:
            raise ConfigError(
                f"policy.activation {self.activation!r}; valid: {', '.join(ACTIVATIONS)}"
            )
        if self.solver not in ("adam", "lbfgs"):
            raise ConfigError(f"policy.solver {self.solver!r}; valid: adam, lbfgs")
        if self.max_iter < 1:
            raise ConfigError(f"policy.max_iter must be >= 1, got {self.max_iter}")
        if not self.learning_rate > 0:
            raise ConfigError(f"policy.learning_rate must be > 0, got {self.learning_rate}")
        if self.batch_size < 1:
            raise ConfigError(f"policy.batch_size must be >= 1, got {self.batch_size}")
        if self.alpha < 0:
            raise ConfigError(f"policy.alpha must be >= 0, got {self.alpha}")
        if self.samples_per_run < 0:
            raise ConfigError(f"policy.samples_per_run must be >= 0, got {self.samples_per_run}")


@dataclass(frozen=True)
class TrainConfig:
    """Everything ``dmptamp train`` uses (defaults: the thesis's)."""

    dmp: DMPConfig = field(default_factory=DMPConfig)
    pi2: PI2Config = field(default_factory=PI2Config)
    library: LibraryConfig = field(default_factory=LibraryConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)

    def validate(self) -> None:
        """Validate every section (the formulation name included)."""
        from dmptamp.dmp.formulations import FORMULATIONS

        FORMULATIONS.lookup(self.dmp.formulation)
        for section in (self.dmp, self.pi2, self.library, self.policy):
            section.validate()
