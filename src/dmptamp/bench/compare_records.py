"""The comparison's values: a system, a job, what one job gives, what ``compare.json`` holds.

A :class:`SystemSpec` describes a system and a :class:`ComparisonJob` one system on one task; a
:class:`ComparisonRecord` is what solving it gives, and a :class:`ComparisonResult` everything a
run gives. All are frozen, and the first three picklable (a job goes to a worker process, its
record comes back). Running them is :mod:`dmptamp.bench.compare`, which re-exports every name
here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from dmptamp.errors import BenchError, InputError
from dmptamp.symbolic.task import Task
from dmptamp.tamp.records import SolveResult

if TYPE_CHECKING:
    from dmptamp.baselines.config import ClassicalConfig
    from dmptamp.baselines.idtmp.config import IdtmpConfig
    from dmptamp.tamp.config import TampConfig

FORMAT_VERSION = 1

#: The system kinds :class:`SystemSpec` describes.
SYSTEM_KINDS = ("dmptamp", "idtmp", "classical")
#: What each kind keeps between the tasks of one process (fairness rule 8), for ``compare.json``.
CACHING = {
    "dmptamp": (
        "keeps the task planner's parsed domain and ground operators between tasks "
        "(dmptamp.symbolic.grounding, keyed by domain, objects and static facts; a task whose "
        "operators are cached is grounded from its facts, its PDDL neither written nor parsed; "
        "one cache per process, primed by the unrecorded cold-start task) and the shape policy "
        "(loaded once); a fresh world per task, nothing else"
    ),
    "classical": (
        "the same task planner as dmptamp, so the same grounding cache (one per process, shared "
        "with dmptamp's rows, primed by the cold-start task); OMPL's problem, planner and "
        "checker set up per query; a fresh world per task, nothing else"
    ),
    "classical-fd": (
        "nothing between tasks: Fast Downward runs as a new process per planner call "
        "(translation and grounding every time); OMPL set up per query; a fresh world per task"
    ),
    "idtmp": (
        "keeps the SMT step template per grid, cube set and invariants setting "
        "(IdtmpConfig.cache_encoding; built by the cold-start task); a fresh Z3 context and "
        "solver, prefix cache and world per task, OMPL set up per query"
    ),
}


class CompareError(BenchError, InputError):
    """Invalid comparison settings (plan lengths, seeds, mode)."""


@dataclass(frozen=True)
class ComparisonResult:
    """Everything ``compare.json`` holds.

    Attributes:
        settings: Plan lengths, seeds, mode, limits, timing, and per system what it keeps
            between tasks (``caching``).
        rows: One per system and plan length (see :func:`summarise_rows`).
        tasks: One record per system and task.
        ratios: Per plan length: each baseline's median online total over each dmptamp
            system's (``<baseline>_over_<dmptamp system>``, :func:`ratios`).
        training: dmptamp's offline training seconds (from the policy's ``train.json``) or None.
        cold_start: Seconds of the first (warm-up) solve per system and of building a world.
        published: Anchors that are not rerun here, labelled "as published": IDTMP's curve
            (``label``, ``task_s``, ``motion_s_range``) and VAMP's figure (``vamp``).
    """

    settings: dict[str, Any]
    rows: tuple[dict[str, Any], ...]
    tasks: tuple[ComparisonRecord, ...]
    ratios: tuple[dict[str, Any], ...] = ()
    training: dict[str, Any] | None = None
    cold_start: dict[str, float] = field(default_factory=dict)
    published: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data, as written to ``compare.json``."""
        return {
            "format_version": FORMAT_VERSION,
            "settings": self.settings,
            "rows": list(self.rows),
            "ratios": list(self.ratios),
            "training": self.training,
            "cold_start": self.cold_start,
            "published": self.published,
            "tasks": [r.to_dict() for r in self.tasks],
        }


def _task_fields(task: Task) -> tuple[Any, ...]:
    """A task as plain, picklable values (``Task`` keeps read-only mapping views)."""
    return (
        task.n_rows, task.n_cols, dict(task.start), dict(task.goal), task.empty_goal_cells,
        task.name,
    )  # fmt: skip


@dataclass(frozen=True)
class ComparisonRecord:
    """One system on one comparison task (picklable: a worker may return it).

    Attributes:
        system: The solver's name.
        plan_length: The task's optimal plan length [moves].
        seed: The seed index within the plan length.
        task: The task.
        result: What the solver returned.
        world_build_s: Seconds to build the task's world (not online compute).
    """

    system: str
    plan_length: int
    seed: int
    task: Task
    result: SolveResult
    world_build_s: float = 0.0

    def __reduce__(self) -> tuple[Any, ...]:
        return (_record, (*_task_fields(self.task), self.system, self.plan_length, self.seed,
                          self.result, self.world_build_s))  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The task's entry of compare.json (times: online compute, design.md §11)."""
        t = self.result.timing
        return {
            "system": self.system,
            "plan_length": self.plan_length,
            "seed": self.seed,
            "task": self.task.name,
            "status": self.result.status.value,
            "executed_plan_length": len(self.result.plan),
            "total_s": t.online_s,
            "task_s": t.task_s,
            "motion_s": t.motion_s,
            "integration_s": t.integration_s,
            "execution_s": t.execution_s,
            "search_s": t.search_s,
            "encode_s": t.encode_s,
            "robot_time_s": self.result.robot_time_s,
            "tcp_path_length_m": self.result.tcp_path_length_m,
            "counters": dict(self.result.counters),
            "message": self.result.message,
        }


def _record(*args: Any) -> ComparisonRecord:
    *fields, system, n, seed, result, build_s = args
    return ComparisonRecord(system, n, seed, Task(*fields), result, build_s)


@dataclass(frozen=True)
class SystemSpec:
    """A frozen, picklable description of one system, from which a worker builds its solver.

    Attributes:
        name: The row's name (``dmptamp``, ``dmptamp-optimal``, ``idtmp``, ``classical``, ...).
        kind: One of :data:`SYSTEM_KINDS`.
        stream: The system's number in the run; the seed of each task is ``[root seed, plan
            length, seed index, stream]`` (so results do not depend on where a task runs).
        mode: dmptamp's task-planning mode (kind ``dmptamp``).
        tamp: dmptamp's executive settings (kind ``dmptamp``; None: the defaults).
        idtmp: The IDTMP-style baseline's settings (kind ``idtmp``; None: the defaults).
        classical: The classical baseline's settings (kind ``classical``; None: the defaults).
        policy_dir: The shape policy's directory (kind ``dmptamp``; None: the cached default
            policy, :func:`dmptamp.policy.default_policy`).
    """

    name: str
    kind: str
    stream: int
    mode: str = "satisficing"
    tamp: TampConfig | None = None
    idtmp: IdtmpConfig | None = None
    classical: ClassicalConfig | None = None
    policy_dir: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in SYSTEM_KINDS:
            raise CompareError(
                f"unknown system kind {self.kind!r}; valid: {', '.join(SYSTEM_KINDS)}"
            )
        if self.mode not in ("satisficing", "optimal"):
            raise CompareError(
                f"unknown task-planning mode {self.mode!r}; valid: satisficing, optimal"
            )

    @property
    def caching(self) -> str:
        """What the system keeps between tasks (fairness rule 8)."""
        if self.kind == "classical":
            engine = self.classical.engine if self.classical is not None else "auto"
            return CACHING["classical-fd" if engine == "fast-downward" else "classical"]
        return CACHING[self.kind]


@dataclass(frozen=True)
class ComparisonJob:
    """One system on one comparison task: the argument of :func:`solve_one` (picklable).

    Attributes:
        system: The system.
        plan_length: The task's optimal plan length [moves].
        seed_index: The task's seed index within its plan length.
        task: The task.
        root_seed: The run's root seed (also seeds the cold-start task).
    """

    system: SystemSpec
    plan_length: int
    seed_index: int
    task: Task
    root_seed: int = 0

    def __reduce__(self) -> tuple[Any, ...]:
        return (_job, (*_task_fields(self.task), self.system, self.plan_length, self.seed_index,
                       self.root_seed))  # fmt: skip

    @property
    def entropy(self) -> list[int]:
        """The seed of the task's generator."""
        return [self.root_seed, self.plan_length, self.seed_index, self.system.stream]


def _job(*args: Any) -> ComparisonJob:
    *fields, system, n, i, root = args
    return ComparisonJob(system, n, i, Task(*fields), root)
