"""What a TAMP solver reports: frozen records of tasks, actions, attempts, movements and shapes.

Every solver (dmptamp's executive, the baselines) returns a :class:`SolveResult` built from these
records, so the experiments, the comparison and the reports read all systems alike. Each record
has one ``to_dict`` that gives its part of ``results.json`` (:data:`FORMAT_VERSION`).

Times are wall-clock seconds. *Online compute* is everything a solver computes to decide and
check what the robot does — task planning, and per movement observation, encoding, shape
prediction, rollout, IK, sampling-based planning, validation and the checks — and excludes
simulated execution and the time parameterisation of the executed paths (reported as stages of
their own, the same way for every system).
"""

from __future__ import annotations

import dataclasses
import enum
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from dmptamp.symbolic.task import PickPlace
from dmptamp.timing import PathMetrics

#: results.json's format: 2 = typed records (stages incl. ``plan`` and ``timing``, movements
#: with path metrics, shapes tried with every field).
FORMAT_VERSION = 2


class SolveStatus(enum.Enum):
    """Outcome of a whole task."""

    SUCCESS = "success"  # every action executed and the observed state equals the goal
    NO_PLAN = "no_plan"  # the task planner proved or reported that no plan exists
    MOTION_FAILED = "motion_failed"  # an action failed to ground or execute within its retries
    TIMEOUT = "timeout"  # the wall-clock limit ran out
    WORKER_LOST = "worker_lost"  # distributed runs: its worker died on every allowed attempt


class MovementStatus(enum.Enum):
    """Outcome of one movement (a pick or a place)."""

    SUCCESS = "success"
    NO_VALID_SHAPE = "no_valid_shape"  # no shape tried gave a valid joint path
    GOAL_INFEASIBLE = "goal_infeasible"  # the goal configuration itself collides or is out of reach
    IK_FAILED = "ik_failed"  # no IK solution for a configuration the movement needs
    NO_PATH = "no_path"  # a sampling-based planner found no path
    TIMEOUT = "timeout"  # the solver's time limit ran out during the movement
    COLLISION = "collision"  # execution stopped at an unexpected contact
    DROPPED = "dropped"  # the held cube slipped out during the movement
    TRACKING_ERROR = "tracking_error"
    START_MISMATCH = "start_mismatch"
    INVALID_INPUT = "invalid_input"
    GRASP_FAILED = "grasp_failed"  # the gripper closed on no cube, or on another one
    RELEASE_FAILED = "release_failed"  # the cube stuck to the pads after opening


#: Stage names of one action, in pipeline order.
STAGES = (
    "observe", "encode", "policy", "rollout", "ik", "plan", "validate", "timing", "metrics",
    "execute", "check",
)  # fmt: skip
#: Stages outside online compute: the time parameterisation of the executed paths, measuring
#: their quality, and simulated execution.
OFFLINE_STAGES = ("timing", "metrics", "execute")
#: Stages of motion generation (TMKit's "motion" component).
MOTION_STAGES = ("encode", "policy", "rollout", "ik", "plan", "validate")


@dataclass(frozen=True)
class StageTimes:
    """Wall-clock seconds per stage of one action (or summed over several)."""

    observe: float = 0.0
    encode: float = 0.0
    policy: float = 0.0
    rollout: float = 0.0
    ik: float = 0.0
    plan: float = 0.0  # sampling-based motion planning (the baselines)
    validate: float = 0.0
    timing: float = 0.0  # time-optimal parameterisation of the executed paths
    metrics: float = 0.0  # path metrics of the executed paths (forward kinematics, clearances)
    execute: float = 0.0  # simulated execution, gripper included
    check: float = 0.0

    @property
    def online_s(self) -> float:
        """Online compute: every stage but time parameterisation, metrics and execution."""
        return sum(getattr(self, s) for s in STAGES if s not in OFFLINE_STAGES)

    @property
    def motion_s(self) -> float:
        """Motion generation: encoding, policy, rollout, IK, planning, validation."""
        return sum(getattr(self, s) for s in MOTION_STAGES)

    @property
    def offline_s(self) -> float:
        """What online compute leaves out: time parameterisation, metrics, execution."""
        return sum(getattr(self, s) for s in OFFLINE_STAGES)

    def __add__(self, other: StageTimes) -> StageTimes:
        return StageTimes(**{s: getattr(self, s) + getattr(other, s) for s in STAGES})

    @classmethod
    def of(cls, seconds: Mapping[str, float]) -> StageTimes:
        """From a stage -> seconds mapping (unknown stage names are an error)."""
        return cls(**{k: float(v) for k, v in seconds.items()})

    def to_dict(self) -> dict[str, float]:
        """Stage -> seconds."""
        return {s: getattr(self, s) for s in STAGES}


class StageTimer:
    """Accumulates wall-clock seconds per stage (``with timer("ik"): ...``).

    Calling the timer returns a plain context manager (no generator frame per use: the executive
    enters a dozen per action, each right after simulated execution, when the interpreter's
    caches are cold).
    """

    def __init__(self) -> None:
        self.seconds: dict[str, float] = dict.fromkeys(STAGES, 0.0)

    def __call__(self, stage: str) -> _Timing:
        if stage not in self.seconds:
            raise ValueError(f"unknown stage {stage!r}; stages: {', '.join(STAGES)}")
        return _Timing(self.seconds, stage)

    def times(self) -> StageTimes:
        """The seconds so far."""
        return StageTimes.of(self.seconds)


class _Timing:
    """One timed stage of a :class:`StageTimer`: adds the seconds spent inside to its stage."""

    __slots__ = ("_seconds", "_stage", "_t0")

    def __init__(self, seconds: dict[str, float], stage: str) -> None:
        self._seconds, self._stage = seconds, stage
        self._t0 = 0.0

    def __enter__(self) -> None:
        self._t0 = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        self._seconds[self._stage] += time.perf_counter() - self._t0


@dataclass(frozen=True)
class ShapeTried:
    """One shape tried for a movement, in the order tried.

    Attributes:
        inputs: (r_c, r_L) of the shape, or None for a straight line.
        status: ``success``, or why it was rejected (``ik_failed``, ``collision``,
            ``invalid_input``).
        step: The first waypoint that failed (IK) or collided.
        bodies: The colliding pair (robot or held cube first).
        message: Explanation.
        source: The shape source that produced it (e.g. ``policy``).
    """

    inputs: tuple[float, float] | None
    status: str
    step: int | None = None
    bodies: tuple[str, str] | None = None
    message: str = ""
    source: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return {
            "inputs": None if self.inputs is None else list(self.inputs),
            "status": self.status,
            "step": self.step,
            "bodies": None if self.bodies is None else list(self.bodies),
            "message": self.message,
            "source": self.source,
        }


@dataclass(frozen=True)
class MovementRecord:
    """One movement of one attempt.

    Attributes:
        kind: ``pick``, ``place_obstacle``, ``place_free`` (dmptamp's classes, design.md §9) or
            ``place`` (a system that does not encode obstacles).
        status: Outcome.
        inputs: (r_c, r_L) of the shape executed, or of the first shape asked for if none was
            valid; None for a straight line or a sampled path.
        l_d: Horizontal start→goal distance [m].
        shapes_tried: Every shape tried, in order.
        obstacles: The cubes found in the corridor.
        clipped: A requested r_c was clipped to the policy's trained range.
        message: Explanation on failure.
        quality: Path metrics of the joint path that ran (robot time from the shared time-optimal
            parameterisation), or None if none ran.
        goal_collision: For ``GOAL_INFEASIBLE``: the pair colliding at the goal configuration
            itself (robot or held cube first), or None when the goal is out of reach.
        yaw_offset: Quarter turns added to the gripper's goal yaw (another pair of faces) [rad].
    """

    kind: str
    status: MovementStatus
    inputs: tuple[float, float] | None = None
    l_d: float = 0.0
    shapes_tried: tuple[ShapeTried, ...] = ()
    obstacles: tuple[str, ...] = ()
    clipped: bool = False
    message: str = ""
    quality: PathMetrics | None = None
    goal_collision: tuple[str, str] | None = None
    yaw_offset: float = 0.0

    @property
    def shape_fallback(self) -> bool:
        """More than one shape had to be tried."""
        return len(self.shapes_tried) > 1

    @property
    def ok(self) -> bool:
        """The movement succeeded."""
        return self.status is MovementStatus.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return {
            "kind": self.kind,
            "status": self.status.value,
            "inputs": None if self.inputs is None else list(self.inputs),
            "l_d": self.l_d,
            "shape_fallback": self.shape_fallback,
            "shapes_tried": [s.to_dict() for s in self.shapes_tried],
            "obstacles": list(self.obstacles),
            "clipped": self.clipped,
            "message": self.message,
            "quality": None if self.quality is None else self.quality.to_dict(),
            "goal_collision": None if self.goal_collision is None else list(self.goal_collision),
            "yaw_offset": self.yaw_offset,
        }

    @property
    def executed(self) -> bool:
        """Whether anything ran (a path was found and handed to the robot)."""
        return self.quality is not None


@dataclass(frozen=True)
class ExecutiveEvent:
    """Something the executive noticed or did about it, at a simulated time.

    Attributes:
        sim_time: The world's simulated time [s].
        kind: ``mismatch`` (the observed state differs from the expected one), ``dropped``,
            ``collision``, ``goal_infeasible``, ``rerouted`` (a place went to another cell),
            ``rescued`` (a cube off every cell was put back on one), ``replanned``.
        detail: In words.
    """

    sim_time: float
    kind: str
    detail: str

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return {"sim_time": self.sim_time, "kind": self.kind, "detail": self.detail}


@dataclass(frozen=True)
class AttemptRecord:
    """One attempt at an action: a pick (if the cube was not held yet), a place, the check.

    Attributes:
        attempt: 1-based.
        pick: The pick movement, or None.
        place: The place movement, or None.
        observed_matches_plan: After the place, whether the observed symbolic state is the one
            the plan expects (None if no check ran).
        message: Why the attempt stopped early, if it did.
        rerouted: The place into another cell when the target cell was taken, or None.
    """

    attempt: int
    pick: MovementRecord | None = None
    place: MovementRecord | None = None
    observed_matches_plan: bool | None = None
    message: str = ""
    rerouted: MovementRecord | None = None

    @property
    def movements(self) -> tuple[MovementRecord, ...]:
        """Its pick, place and re-routed place, those that were tried."""
        return tuple(m for m in (self.pick, self.place, self.rerouted) if m is not None)

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return {
            "attempt": self.attempt,
            "pick": None if self.pick is None else self.pick.to_dict(),
            "place": None if self.place is None else self.place.to_dict(),
            "observed_matches_plan": self.observed_matches_plan,
            "message": self.message,
            "rerouted": None if self.rerouted is None else self.rerouted.to_dict(),
        }


@dataclass(frozen=True)
class ActionRecord:
    """One action of the plan as executed, with every attempt.

    Attributes:
        index: Position in the order of execution (re-planned actions continue the count).
        action: The ``pickplace`` action.
        ok: The action reached its expected state.
        attempts: Every attempt, in order.
        stages: Seconds per stage, summed over the attempts.
        horizon: The task planner's horizon when the action was planned (SMT planners).
    """

    index: int
    action: PickPlace
    ok: bool
    attempts: tuple[AttemptRecord, ...]
    stages: StageTimes = field(default_factory=StageTimes)
    horizon: int | None = None

    @property
    def first_attempt_success(self) -> bool:
        """Succeeded at the first attempt."""
        return self.ok and len(self.attempts) == 1

    @property
    def shape_fallbacks(self) -> int:
        """Movements that needed more than one shape, over all attempts."""
        return sum(m.shape_fallback for a in self.attempts for m in a.movements)

    @property
    def pick(self) -> MovementRecord | None:
        """The latest pick (of the attempt that completed the action, on success)."""
        return next((a.pick for a in reversed(self.attempts) if a.pick is not None), None)

    @property
    def place(self) -> MovementRecord | None:
        """The latest place."""
        return next((a.place for a in reversed(self.attempts) if a.place is not None), None)

    @property
    def online_s(self) -> float:
        """Online compute of this action."""
        return self.stages.online_s

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        pick, place = self.pick, self.place
        return {
            "index": self.index,
            "cube": self.action.cube,
            "from": list(self.action.from_cell),
            "to": list(self.action.to_cell),
            "status": "success" if self.ok else "failed",
            "attempts": len(self.attempts),
            "first_attempt_success": self.first_attempt_success,
            "shape_fallbacks": self.shape_fallbacks,
            "pick": None if pick is None else pick.to_dict(),
            "place": None if place is None else place.to_dict(),
            "attempt_log": [a.to_dict() for a in self.attempts],
            "stages_s": self.stages.to_dict(),
            "online_s": self.online_s,
            "horizon": self.horizon,
        }


@dataclass(frozen=True)
class SolveTiming:
    """Per-task wall-clock seconds, as TMKit reports them (design.md §11).

    Attributes:
        task_s: Task planning (the whole planner call(s)).
        motion_s: Motion generation: encoding, policy or sampling, rollout, IK, validation.
        integration_s: The rest of the online compute (bookkeeping, observation, checks).
        execution_s: Simulated execution (not online compute).
        timing_s: Time parameterisation and path metrics of the executed paths (not online
            compute).
        search_s: The task planner's search alone where it reports it, else None.
        encode_s: Building the task planner's encoding where it reports it (SMT), else None.
    """

    task_s: float
    motion_s: float
    integration_s: float
    execution_s: float
    timing_s: float = 0.0
    search_s: float | None = None
    encode_s: float | None = None

    @property
    def online_s(self) -> float:
        """Online compute: task planning + motion + integration."""
        return self.task_s + self.motion_s + self.integration_s

    def to_dict(self) -> dict[str, float | None]:
        """Plain data, online compute included."""
        return {**dataclasses.asdict(self), "online_s": self.online_s}


@dataclass(frozen=True)
class SolveResult:
    """What a solver returns for one task.

    Attributes:
        status: Outcome.
        plan: The plan that was executed (the last plan if re-planned).
        timing: Per-component times.
        actions: One record per action as executed.
        counters: Solver-specific counts (re-plans, SMT checks, motion queries, ...).
        message: Human-readable note on failures.
        notes: What the solver did that a reader should know (e.g. "re-planned from the observed
            state: it differed from the task's start in cells ...").
        events: What the solver noticed during execution and did about it, in time order.
    """

    status: SolveStatus
    plan: tuple[PickPlace, ...]
    timing: SolveTiming
    actions: tuple[ActionRecord, ...] = ()
    counters: Mapping[str, int] = field(default_factory=dict)
    message: str = ""
    notes: tuple[str, ...] = ()
    events: tuple[ExecutiveEvent, ...] = ()

    @property
    def ok(self) -> bool:
        """The task reached its goal."""
        return self.status is SolveStatus.SUCCESS

    def movements(self) -> tuple[MovementRecord, ...]:
        """The movements of the attempts that completed (or last tried) each action."""
        return tuple(m for a in self.actions for m in (a.pick, a.place) if m is not None)

    def executed(self) -> tuple[MovementRecord, ...]:
        """Every movement that ran, of every attempt, in order."""
        return tuple(
            m
            for a in self.actions
            for attempt in a.attempts
            for m in attempt.movements
            if m.quality is not None
        )

    @property
    def robot_time_s(self) -> float:
        """The robot's time for the task: the time-optimal durations of every movement that ran
        (design.md §11, rule 10) [s]."""
        return sum(m.quality.robot_time_s for m in self.executed() if m.quality is not None)

    @property
    def tcp_path_length_m(self) -> float:
        """How far the TCP travelled over every movement that ran [m]."""
        return sum(m.quality.tcp_path_length_m for m in self.executed() if m.quality is not None)
