"""DMP configuration (the thesis's values as defaults)."""

from __future__ import annotations

from dataclasses import dataclass

from dmptamp.errors import ConfigError


@dataclass(frozen=True)
class DMPConfig:
    """Settings shared by every DMP formulation.

    Attributes:
        formulation: Registered formulation name (``"thesis"`` or ``"ijspeert"``).
        n_steps: Time steps N of a rollout (thesis: 200).
        tau: Duration τ of the demonstration and of every rollout [s] (thesis: 15).
        n_basis: Gaussian basis functions per dimension (thesis: 10).
        demo_length: Length l_demo of the straight minimum-jerk demonstration along +X [m]
            (thesis: 0.15).
    """

    formulation: str = "thesis"
    n_steps: int = 200
    tau: float = 15.0
    n_basis: int = 10
    demo_length: float = 0.15

    def validate(self) -> None:
        """Raise :class:`ConfigError` for values outside their valid range."""
        if self.n_steps < 3:
            raise ConfigError(f"dmp.n_steps must be >= 3, got {self.n_steps}")
        if not self.tau > 0:
            raise ConfigError(f"dmp.tau must be > 0 s, got {self.tau}")
        if self.n_basis < 2:
            raise ConfigError(f"dmp.n_basis must be >= 2, got {self.n_basis}")
        if not self.demo_length > 0:
            raise ConfigError(f"dmp.demo_length must be > 0 m, got {self.demo_length}")
