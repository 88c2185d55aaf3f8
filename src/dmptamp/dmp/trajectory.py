"""The trajectory value every DMP rollout returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.errors import DMPError


@dataclass(frozen=True)
class Trajectory:
    """A time-major Cartesian trajectory.

    Attributes:
        ts: Time stamps, shape (n_steps,) [s].
        ys: Positions, shape (n_steps, 3) [m].
        yds: Velocities, shape (n_steps, 3) [m/s].
        ydds: Accelerations, shape (n_steps, 3) [m/s²].
    """

    ts: np.ndarray
    ys: np.ndarray
    yds: np.ndarray
    ydds: np.ndarray

    def __post_init__(self) -> None:
        n = self.ts.shape[0]
        if self.ts.ndim != 1:
            raise DMPError(f"ts must have shape (n_steps,), got {self.ts.shape}")
        for name in ("ys", "yds", "ydds"):
            arr = getattr(self, name)
            if arr.ndim != 2 or arr.shape[0] != n:
                raise DMPError(f"{name} must have shape ({n}, n_dims), got {arr.shape}")

    @property
    def n_steps(self) -> int:
        """Number of time steps."""
        return int(self.ts.shape[0])

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return float(self.ts[-1] - self.ts[0])
