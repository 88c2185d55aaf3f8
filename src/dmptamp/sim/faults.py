"""Faults injected into the simulated world, to test what an executive does when things go wrong.

A :class:`FaultyWorld` is a :class:`~dmptamp.sim.World` that, seeded and at configurable rates,

* **push** — displaces a resting cube (not held) between movements, by a random distance in a
  random direction, sometimes into another cell;
* **slip** — opens the gripper partway through a place: the held cube drops while it is carried;
* **block** — puts another cube into the target cell of a place as the place is planned
  (not when it would land in the gripper's reach or on another cube, the rule a push follows);
* **noise** — adds Gaussian error to every observed cube position (σ in mm) and yaw;
* **knock** — nudges a resting cube near the gripper while a movement runs.

Every fault is logged as a :class:`FaultEvent` with the simulated time, the cube, what it did and
whether it changed the symbolic state (which cube occupies which cell), so that a benchmark can
tell whether the executive noticed and recovered. Noise never changes the world, only what the
robot sees: :meth:`FaultyWorld.true_observation` is the state without it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmptamp.errors import ConfigError
from dmptamp.sim.config import Cell, SceneConfig, SimSettings
from dmptamp.sim.observe import Observation, observe
from dmptamp.sim.results import ExecutionResult, GraspResult, Grounding
from dmptamp.sim.validation import CheckContext
from dmptamp.sim.world import World

#: The fault kinds, in the order they are drawn.
FAULT_KINDS = ("push", "slip", "block", "noise", "knock")
TRIES = 10  # directions drawn for a push or a knock before it is given up


@dataclass(frozen=True)
class FaultConfig:
    """Which faults to inject and how often.

    Attributes:
        kinds: The fault kinds enabled (of :data:`FAULT_KINDS`).
        push_rate: Probability of a push after each movement.
        slip_rate: Probability that a place drops its cube.
        block_rate: Probability that a place's target cell gets blocked.
        knock_rate: Probability that a movement knocks a cube.
        noise_mm: σ of the observation noise on cube positions [mm] (yaw: σ / 40 mm [rad]).
        push_range: Smallest and largest push [m].
        knock_range: Smallest and largest knock [m].
        seed: Seed of the faults' own generator (mixed with the task's seed).
    """

    kinds: tuple[str, ...] = ()
    push_rate: float = 0.05
    slip_rate: float = 0.05
    block_rate: float = 0.05
    knock_rate: float = 0.05
    noise_mm: float = 1.0
    push_range: tuple[float, float] = (0.01, 0.08)
    knock_range: tuple[float, float] = (0.005, 0.02)
    seed: int = 0

    def __post_init__(self) -> None:
        unknown = [k for k in self.kinds if k not in FAULT_KINDS]
        if unknown:
            raise ConfigError(f"unknown fault kinds {unknown}; valid: {', '.join(FAULT_KINDS)}")
        for name in ("push_rate", "slip_rate", "block_rate", "knock_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"faults.{name} must be in [0, 1], got {value}")
        if self.noise_mm < 0:
            raise ConfigError(f"faults.noise_mm must be >= 0, got {self.noise_mm}")
        for name in ("push_range", "knock_range"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi:
                raise ConfigError(f"faults.{name} must be 0 <= low <= high, got ({lo}, {hi})")

    @classmethod
    def parse(cls, text: str, **overrides: Any) -> FaultConfig:
        """From ``"push,slip,block,noise"`` (and keyword overrides such as ``push_rate=0.1``)."""
        kinds = tuple(k.strip() for k in text.split(",") if k.strip())
        return cls(kinds=kinds, **overrides)

    def enabled(self, kind: str) -> bool:
        """Whether ``kind`` is injected."""
        return kind in self.kinds

    def to_dict(self) -> dict[str, Any]:
        """Plain data for results.json."""
        return {
            "kinds": list(self.kinds),
            "push_rate": self.push_rate,
            "slip_rate": self.slip_rate,
            "block_rate": self.block_rate,
            "knock_rate": self.knock_rate,
            "noise_mm": self.noise_mm,
            "push_range": list(self.push_range),
            "knock_range": list(self.knock_range),
            "seed": self.seed,
        }


@dataclass(frozen=True)
class FaultEvent:
    """One injected fault.

    Attributes:
        kind: One of :data:`FAULT_KINDS`.
        sim_time: Simulated time of the injection [s].
        cube: The cube it moved, dropped or put in the way (None for noise).
        detail: What happened, in words.
        before: The cube's cell before (None if it occupied none).
        after: Its cell after (None if it occupies none).
        changes_state: Whether the symbolic state (cube -> cell) changed.
    """

    kind: str
    sim_time: float
    cube: str | None
    detail: str
    before: Cell | None = None
    after: Cell | None = None
    changes_state: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return {
            "kind": self.kind,
            "sim_time": self.sim_time,
            "cube": self.cube,
            "detail": self.detail,
            "before": None if self.before is None else list(self.before),
            "after": None if self.after is None else list(self.after),
            "changes_state": self.changes_state,
        }


@dataclass
class _Pending:
    """A fault armed for the movement under way."""

    kind: str
    at: float  # simulated time at which it fires
    done: bool = False


class FaultyWorld(World):
    """A :class:`World` that injects the faults of ``faults`` (module docstring).

    Args:
        config: The scene.
        faults: What to inject.
        rng: The faults' generator (seed it from the task for reproducible runs).
        settings: Physics settings.
    """

    def __init__(
        self,
        config: SceneConfig | None,
        faults: FaultConfig,
        rng: np.random.Generator,
        settings: SimSettings | None = None,
    ) -> None:
        super().__init__(config, settings)
        self.faults = faults
        self._rng = rng
        self.events: list[FaultEvent] = []
        self._pending: _Pending | None = None
        self._blocked_for: float | None = None  # the place whose target was already considered
        self._noise_logged = False

    def _control_update(self, t: float) -> None:
        """Faults during a movement (:meth:`_during_movement`), then ``on_control``, if set."""
        self._during_movement(t)
        super()._control_update(t)

    # -- helpers ------------------------------------------------------------------------------

    def _placement(self) -> dict[str, Cell]:
        return self.true_observation().placement()

    def _resting(self, exclude: tuple[str | None, ...] = ()) -> list[str]:
        """Cubes standing on a cell, not held, not in ``exclude``."""
        placed = self._placement()
        return [c for c in self.cube_names if c in placed and c != self.held and c not in exclude]

    def _log(self, kind: str, cube: str | None, detail: str, before: dict[str, Cell]) -> None:
        after = self._placement()
        cell_before = None if cube is None else before.get(cube)
        cell_after = None if cube is None else after.get(cube)
        self.events.append(
            FaultEvent(kind, self.sim_time, cube, detail, cell_before, cell_after, before != after)
        )

    def _displace(self, kind: str, cube: str, distance: float, away: bool = False) -> None:
        """Move ``cube`` by ``distance`` in a random direction (``away``: roughly from the TCP);
        up to :data:`TRIES` directions are drawn until the cube lands clear of the other cubes
        and the gripper (else no fault)."""
        before = self._placement()
        pos = np.array(self.data.xpos[self.model.body(cube).id][:2])
        for _ in range(TRIES):
            angle = float(self._rng.uniform(-math.pi, math.pi))
            if away:
                off = pos - self.tip_position()[:2]
                angle = math.atan2(off[1], off[0]) + float(self._rng.uniform(-0.5, 0.5))
            xy = pos + distance * np.array([math.cos(angle), math.sin(angle)])
            if not self._collides(cube, xy):
                self.move_cube(cube, xy, float(self._rng.uniform(-0.3, 0.3)))
                self._log(kind, cube, f"{kind}ed {cube} by {1000 * distance:.0f} mm", before)
                return

    def _collides(self, cube: str, xy: np.ndarray) -> bool:
        """Whether ``cube`` put at ``xy`` would overlap another cube or the gripper's reach, or
        leave the grid."""
        size = self.config.cubes[self.cube_names.index(cube)].size
        tip = self.tip_position()
        if tip[2] - self.table_height < 0.2 and np.hypot(*(tip[:2] - xy)) < 0.09:
            return True  # into the (open) gripper: a cube does not teleport into a robot
        for other in self.cube_names:
            if other == cube:
                continue
            p = self.data.xpos[self.model.body(other).id]
            other_size = self.config.cubes[self.cube_names.index(other)].size
            if np.abs(p[:2] - xy).max() < (size + other_size) / 2 * math.sqrt(2) + 0.002:
                return True
        centres = np.array([self.cell_centre(c) for c in self.config.cells])
        lo, hi = centres.min(axis=0) - 0.06, centres.max(axis=0) + 0.06
        return bool((xy < lo).any() or (xy > hi).any())

    # -- observation with noise ---------------------------------------------------------------

    def true_observation(self) -> Observation:
        """The observation without noise (what the world really is)."""
        return super().observe()

    def observe(self) -> Observation:
        """The observation, with Gaussian noise on the cubes' positions and yaws if enabled."""
        if not self.faults.enabled("noise") or self.faults.noise_mm == 0:
            return super().observe()
        if not self._noise_logged:
            self._noise_logged = True
            self.events.append(
                FaultEvent("noise", self.sim_time, None, f"σ {self.faults.noise_mm} mm")
            )
        d = self.data
        bodies = np.array([self.model.body(n).id for n in self.cube_names])
        sigma = self.faults.noise_mm / 1000.0
        pos = np.array(d.xpos[bodies])
        pos[:, :2] += self._rng.normal(0.0, sigma, (len(bodies), 2))
        xmat = d.xmat[bodies]
        yaws = np.array([math.atan2(r[3], r[0]) for r in xmat.tolist()])
        yaws += self._rng.normal(0.0, sigma / 0.04, len(bodies))  # an edge's error over 4 cm
        return observe(
            self.cube_names,
            pos,
            yaws,
            np.array(d.xquat[bodies]),
            np.array([c.size for c in self.config.cubes]),
            np.array([c.height for c in self.config.cubes]),
            held=self.held,
            cells=self.config.cells,
            centres=np.array([self.cell_centre(c) for c in self.config.cells]),
            square_side=self.cell_square_side,
            table_height=self.table_height,
            tip=self.tip_position(),
            q=self.q,
        )

    # -- faults around movements --------------------------------------------------------------

    def check_context(self, **kwargs: Any) -> CheckContext:
        """A place about to be checked may find its target cell blocked (``block``)."""
        self._maybe_block(kwargs.get("place_cell"))
        return super().check_context(**kwargs)

    def ground(
        self, start: np.ndarray, goal: np.ndarray, yaws: tuple[float, float], **kwargs: Any
    ) -> Grounding:
        """A place about to be grounded may find its target cell blocked (``block``)."""
        self._maybe_block(kwargs.get("place_cell"))
        return super().ground(start, goal, yaws, **kwargs)

    def _maybe_block(self, cell: Cell | None) -> None:
        """One ``block`` draw per place (however often it is checked) before it is checked."""
        if (
            cell is not None
            and self.held is not None
            and self.faults.enabled("block")
            and self._blocked_for != self.sim_time
        ):
            self._blocked_for = self.sim_time
            if self._rng.random() < self.faults.block_rate:
                self._block(cell)

    def _block(self, cell: Cell) -> None:
        placed = self._placement()
        if cell in placed.values():
            return
        candidates = self._resting()
        if not candidates:
            return
        cube = candidates[int(self._rng.integers(len(candidates)))]
        centre = np.asarray(self.cell_centre(cell))
        if self._collides(cube, centre):
            return  # as for a push: no cube lands in the gripper or on another cube (no fault)
        before = placed
        self.move_cube(cube, centre, 0.0)
        self._log("block", cube, f"put {cube} into the target cell {cell}", before)

    def execute(self, qs: np.ndarray, duration: float = 2.0, **kwargs: Any) -> ExecutionResult:
        """Run a movement with a slip (places) or a knock armed."""
        times = kwargs.get("times")
        length = float(times[-1]) if times is not None else duration
        self._pending = None
        rng, f = self._rng, self.faults
        if self.held is not None and f.enabled("slip") and rng.random() < f.slip_rate:
            self._pending = _Pending("slip", self.sim_time + length * rng.uniform(0.3, 0.7))
        if self._pending is None and f.enabled("knock") and rng.random() < f.knock_rate:
            self._pending = _Pending("knock", self.sim_time + length * rng.uniform(0.2, 0.8))
        try:
            return super().execute(qs, duration, **kwargs)
        finally:
            self._pending = None

    def grasp(self) -> GraspResult:
        """Close the gripper; then maybe a push (between movements)."""
        result = super().grasp()
        self._maybe_push()
        return result

    def release(self) -> GraspResult:
        """Open the gripper; then maybe a push (between movements)."""
        result = super().release()
        self._maybe_push()
        return result

    def _maybe_push(self) -> None:
        if self.faults.enabled("push") and self._rng.random() < self.faults.push_rate:
            self._push()

    def _push(self) -> None:
        candidates = self._resting()
        if not candidates:
            return
        cube = candidates[int(self._rng.integers(len(candidates)))]
        lo, hi = self.faults.push_range
        self._displace("push", cube, float(self._rng.uniform(lo, hi)))

    def _during_movement(self, t: float) -> None:
        p = self._pending
        if p is None or p.done or t < p.at:
            return
        p.done = True
        if p.kind == "slip" and self.held is not None:
            before = self._placement()
            cube = self.held
            self.data.ctrl[self.model.actuator("ur5e/gripper/fingers_actuator").id] = 0.0
            self.data.eq_active[self.model.equality(f"attach_{cube}").id] = 0  # attach mode
            self._log("slip", cube, f"{cube} slipped out of the gripper", before)
        elif p.kind == "knock":
            tip = self.tip_position()
            near = [
                c
                for c in self._resting()
                if np.hypot(*(self.data.xpos[self.model.body(c).id][:2] - tip[:2])) < 0.15
            ]
            if near:
                cube = near[int(self._rng.integers(len(near)))]
                lo, hi = self.faults.knock_range
                self._displace("knock", cube, float(self._rng.uniform(lo, hi)), away=True)


__all__ = ["FAULT_KINDS", "FaultConfig", "FaultEvent", "FaultyWorld"]
