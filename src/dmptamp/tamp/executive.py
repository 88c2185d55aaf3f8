"""dmptamp's own TAMP solver: one planner call, then per action a pick and a place movement.

Follows design.md §8 (Urbaniak 2021, Sect. 3.3, Fig. 3.6): the task planner plans the
``pickplace`` actions; each action's pick and place are grounded and run by
:class:`~dmptamp.tamp.movements.Grounder` (observe, encode, shape, IK, validate, time, execute).

After each place the symbolic state recomputed from the observed cube poses is compared with the
state the plan expects (design.md §8.5). A failed check retries the action from the observed
poses (at most ``max_attempts`` attempts, the thesis's 5) or, when other cubes were displaced into
other cells, re-plans from the observed state; what to do next is a pure decision
(:mod:`dmptamp.tamp.recovery`). Before the first action the observed state is compared with the
task's start: when they differ the task is planned from the observed state and the result says so
(:class:`~dmptamp.tamp.records.SolveResult` ``notes``); a world that cannot hold the task (other
grid, missing cubes, cubes off every cell) is refused with :class:`WorldMismatchError`. Every
attempt is recorded (:mod:`dmptamp.tamp.records`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from dmptamp.errors import InputError, TampError
from dmptamp.symbolic import PlanStatus, plan_task, simulate_plan
from dmptamp.symbolic.task import Cell, PickPlace, Task
from dmptamp.tamp.config import TampConfig
from dmptamp.tamp.movements import Grounder
from dmptamp.tamp.records import (
    ActionRecord,
    AttemptRecord,
    ExecutiveEvent,
    MovementRecord,
    MovementStatus,
    SolveResult,
    SolveStatus,
    SolveTiming,
    StageTimer,
    StageTimes,
)
from dmptamp.tamp.recovery import (
    Decision,
    Next,
    blocking_cube,
    clear_cell,
    decide,
    reroute_cell,
    rescues,
)
from dmptamp.tamp.shapes import ShapeSource, make_shape_source

if TYPE_CHECKING:
    from dmptamp.sim import Observation, World

log = logging.getLogger(__name__)


class WorldMismatchError(TampError, InputError):
    """The world cannot hold the task (another grid, other cubes, cubes off every cell)."""


class ShapePolicyLike(Protocol):
    """What the executive needs of a shape policy (``dmptamp.policy.ShapePolicy``)."""

    @property
    def trained_rl(self) -> tuple[float, ...]: ...

    @property
    def rc_range(self) -> tuple[float, float]: ...

    def predict(self, rc: float, rl: float) -> np.ndarray: ...

    def rollout_positions(
        self,
        rc: float,
        rl: float,
        start: np.ndarray,
        goal: np.ndarray,
        *,
        theta: np.ndarray | None = None,
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class _Acted:
    """An action's every attempt: its record, the last observation (None if none is current),
    what to do next and how many attempts failed."""

    record: ActionRecord
    obs: Observation | None
    decision: Decision
    retries: int


@dataclass(frozen=True)
class _Counts:
    planner_calls: int = 0
    replans: int = 0
    retries: int = 0
    task_s: float = 0.0
    search_s: float | None = None


class DmpTampSolver:
    """dmptamp's TAMP pipeline (implements :class:`~dmptamp.tamp.interface.TampSolver`).

    Args:
        policy: The shape policy (``dmptamp.policy.ShapePolicy``).
        shapes: Where the movements' weights come from: a :class:`~dmptamp.tamp.shapes.ShapeSource`,
            or None for ``config.executive.shapes`` built on ``policy``
            (:func:`~dmptamp.tamp.shapes.make_shape_source`).
        mode: Task-planning mode, ``"satisficing"`` (default) or ``"optimal"``.
        config: Encoder and executive settings.
        name: Solver name in reports.
    """

    def __init__(
        self,
        policy: ShapePolicyLike,
        mode: Literal["satisficing", "optimal"] = "satisficing",
        config: TampConfig | None = None,
        name: str | None = None,
        shapes: ShapeSource | None = None,
    ) -> None:
        if mode not in ("satisficing", "optimal"):
            raise InputError(f"unknown task-planning mode {mode!r}; valid: satisficing, optimal")
        self.policy = policy
        self.mode = mode
        self.config = config or TampConfig()
        self.config.validate()
        self.shapes = shapes or make_shape_source(self.config.executive.shapes, policy)
        if self.config.encoder.continuous_rl and not self.shapes.continuous_rl:
            raise InputError(
                "encoder.continuous_rl needs a policy that accepts continuous r_L; train one "
                "with 'dmptamp train --set policy.continuous_rl=true --out DIR' and pass "
                "--policy DIR"
            )
        self.name = name or ("dmptamp" if mode == "satisficing" else "dmptamp-optimal")
        self.grounder = Grounder(self.shapes, self.config)

    # ----------------------------------------------------------------------------- planning
    def _plan(self, task: Task, counts: _Counts) -> tuple[Any, _Counts]:
        ex = self.config.executive
        result = plan_task(task, mode=self.mode, timeout=ex.planner_timeout, engine=ex.engine)
        search = counts.search_s
        if result.search_s is not None:
            search = (search or 0.0) + float(result.search_s)
        counts = replace(
            counts,
            planner_calls=counts.planner_calls + 1,
            task_s=counts.task_s + float(result.planner_s),
            search_s=search,
        )
        return result, counts

    # ----------------------------------------------------------------------------- actions
    def _attempt(
        self,
        world: World,
        action: PickPlace,
        expected: Mapping[str, Cell],
        i_attempt: int,
        obs: Observation,
        timer: StageTimer,
        rng: np.random.Generator,
        yaw_offset: float,
        events: list[ExecutiveEvent],
        place_raise: float = 0.0,
    ) -> tuple[AttemptRecord, Observation | None]:
        """One attempt at ``action`` from the observation ``obs``; the record and the
        observation after the check (None if no check ran)."""
        yaw_now = world.tip_yaw()
        pick = None
        if obs.held != action.cube:
            if obs.held is not None:
                return AttemptRecord(
                    i_attempt, message=f"holding {obs.held}, expected nothing"
                ), None
            pick, yaw_now = self.grounder.pick(world, obs, action.cube, yaw_now, timer, yaw_offset)
            if not pick.ok:
                _note_failure(events, world, pick)
                return AttemptRecord(i_attempt, pick=pick), None
            with timer("observe"):
                # the other cubes were observed before the pick (the check after the place
                # catches any that moved); the tip and joints are read afresh
                obs = replace(obs, tip=world.tip_position(), q=world.q, held=world.held)
                yaw_now = world.tip_yaw()
        place, _ = self.grounder.place(
            world, obs, action.cube, action.to_cell, yaw_now, timer, rng, yaw_offset, place_raise
        )
        rerouted = None
        blocker = blocking_cube(place.status, place.goal_collision, world.cube_names)
        if not place.ok:
            _note_failure(events, world, place)
        if blocker is not None and world.held == action.cube:
            # the target cell is taken: set the cube down in another free cell, then re-plan
            with timer("observe"):
                now = world.observe()
            covered = [c for _, c in now.partial]
            cell = reroute_cell(
                now.placement(), world.config.cells, (action.from_cell,), action.to_cell, covered
            )
            if cell is not None:
                now = replace(now, tip=world.tip_position(), q=world.q)
                rerouted, _ = self.grounder.place(
                    world, now, action.cube, cell, yaw_now, timer, rng
                )
                events.append(
                    ExecutiveEvent(
                        world.sim_time,
                        "rerouted",
                        f"{action.to_cell} taken by {blocker}: {action.cube} set down in {cell}",
                    )
                )
        with timer("check"):
            after = _look(world, lambda o: o.placement() == dict(expected))
            matches = after.placement() == dict(expected)
        if not matches and after.held is None and (rerouted is not None or place.ok):
            events.append(
                ExecutiveEvent(
                    world.sim_time, "mismatch", "the observed state differs from the plan's"
                )
            )
        return AttemptRecord(i_attempt, pick, place, matches, rerouted=rerouted), after

    def _act(
        self,
        world: World,
        action: PickPlace,
        expected: Mapping[str, Cell],
        index: int,
        obs: Observation | None,
        rng: np.random.Generator,
        events: list[ExecutiveEvent],
    ) -> _Acted:
        """Every attempt at one action, until it reaches ``expected`` or nothing left can change
        the outcome (:func:`dmptamp.tamp.recovery.decide`)."""
        ex = self.config.executive
        timer = StageTimer()
        attempts: list[AttemptRecord] = []
        retries = 0
        yaw_offset = place_raise = 0.0
        decision = Decision(Next.ABORT, "no attempt made")
        for i_attempt in range(1, ex.max_attempts + 1):
            with timer("observe"):
                # nothing moved since the last check: its observation is the current one
                current = obs if obs is not None else world.observe()
            attempt, obs = self._attempt(
                world, action, expected, i_attempt, current, timer, rng, yaw_offset, events,
                place_raise,
            )  # fmt: skip
            attempts.append(attempt)
            decision = decide(
                attempt,
                action,
                None if obs is None else obs.placement(),
                expected,
                held=world.held,
                attempts_left=ex.max_attempts - i_attempt,
                yaw_offset=yaw_offset,
                place_raise=place_raise,
                before=current.placement(),
            )
            if decision.next is not Next.DONE:
                retries += 1
            if decision.next is not Next.RETRY:
                break
            yaw_offset, place_raise = decision.yaw_offset, decision.place_raise
        ok = decision.next is Next.DONE
        record = ActionRecord(index, action, ok, tuple(attempts), timer.times())
        return _Acted(record, obs, decision, retries)

    # ----------------------------------------------------------------------------- solve
    def _start_state(self, task: Task, world: World) -> tuple[dict[str, Cell], Observation, str]:
        """The state to plan from: the task's start if the world shows it, else the observed
        one (and a note saying where they differ)."""
        obs = world.observe()
        if (world.config.n_rows, world.config.n_cols) != (task.n_rows, task.n_cols):
            raise WorldMismatchError(
                f"the world's grid is {world.config.n_rows}x{world.config.n_cols}, "
                f"the task's {task.n_rows}x{task.n_cols}"
            )
        missing = sorted(set(task.start) - set(world.cube_names))
        extra = sorted(set(world.cube_names) - set(task.start))
        if missing or extra:
            raise WorldMismatchError(
                f"the world's cubes differ from the task's: missing {missing}, not in the task "
                f"{extra}"
            )
        observed = obs.placement()
        if observed == dict(task.start):
            return dict(task.start), obs, ""
        off = sorted(set(task.start) - set(observed))
        if off or obs.held is not None:
            where = ", ".join(f"{k} at {np.round(obs.cubes[k].pos, 3).tolist()}" for k in off)
            raise WorldMismatchError(
                f"cubes stand on no cell ({where or 'none'}; held: {obs.held}), so the world "
                "matches no start state"
            )
        by_cell_task = {c: k for k, c in task.start.items()}
        by_cell_seen = {c: k for k, c in observed.items()}
        cells = sorted(c for c in task.cells if by_cell_task.get(c) != by_cell_seen.get(c))
        diff = "; ".join(
            f"{c}: task {by_cell_task.get(c, 'empty')}, observed {by_cell_seen.get(c, 'empty')}"
            for c in cells
        )
        note = f"the observed state differs from the task's start ({diff}); planned from it"
        log.warning("%s: %s", task.name, note)
        return observed, obs, note

    def solve(self, task: Task, world: World, rng: np.random.Generator) -> SolveResult:
        """Plan ``task``, then ground, validate, execute and check every action in ``world``.

        Args:
            task: The task.
            world: The simulated world; its observed state is compared with ``task.start``
                first (the module docstring says what happens when they differ).
            rng: Draws r_L for places without obstacles.

        Returns:
            The result with one record per action in ``actions``, and in ``events`` what the
            executive noticed and did about it (:mod:`dmptamp.tamp.recovery`).

        Raises:
            WorldMismatchError: The world cannot hold the task.
        """
        t_start = time.perf_counter()
        ex = self.config.executive
        counts = _Counts()
        records: list[ActionRecord] = []
        executed: list[PickPlace] = []
        notes: list[str] = []
        events: list[ExecutiveEvent] = []

        def finish(status: SolveStatus, plan: tuple[PickPlace, ...], msg: str = "") -> SolveResult:
            stages = sum((r.stages for r in records), StageTimes())
            total = time.perf_counter() - t_start
            motion = stages.motion_s
            integration = total - counts.task_s - motion - stages.offline_s
            timing = SolveTiming(
                task_s=counts.task_s,
                motion_s=motion,
                integration_s=max(0.0, integration),
                execution_s=stages.execute,
                timing_s=stages.timing + stages.metrics,
                search_s=counts.search_s,
            )
            counters = {
                "planner_calls": counts.planner_calls,
                "replans": counts.replans,
                "retries": counts.retries,
                "shape_fallbacks": sum(r.shape_fallbacks for r in records),
            }
            return SolveResult(
                status, plan, timing, tuple(records), counters, msg, tuple(notes), tuple(events)
            )

        state, obs, note = self._start_state(task, world)
        if note:
            notes.append(note)
            task = replace(task, start=state)
        result, counts = self._plan(task, counts)
        if result.status != PlanStatus.SOLVED:
            return finish(
                SolveStatus.NO_PLAN, (), f"planner: {result.status.value} {result.message}"
            )
        queue = list(result.actions)
        plan: tuple[PickPlace, ...] = tuple(queue)
        last_obs: Observation | None = obs
        while True:
            while queue:
                action = queue.pop(0)
                expected = simulate_plan(state, [action])
                acted = self._act(world, action, expected, len(records), last_obs, rng, events)
                records.append(acted.record)
                counts = replace(counts, retries=counts.retries + acted.retries)
                last_obs = acted.obs
                decision = acted.decision
                if decision.next is Next.DONE:
                    state = expected
                    executed.append(action)
                    continue
                recoverable = (Next.REPLAN, Next.RESCUE, Next.CLEAR)
                if decision.next in recoverable and counts.replans < ex.max_replans:
                    if decision.next is Next.CLEAR and not self._clear(
                        world, action.cube, decision, records, rng, events
                    ):
                        return finish(
                            SolveStatus.MOTION_FAILED,
                            plan,
                            f"action {acted.record.index}: {decision.reason}, which failed",
                        )
                    # cubes that stand on no cell go back on one first: a plan needs them there
                    last_obs = self._rescue(world, expected, records, rng, events)
                    if last_obs is None:
                        return finish(
                            SolveStatus.MOTION_FAILED,
                            plan,
                            f"action {acted.record.index}: {decision.reason}; "
                            "putting the cubes back on cells failed",
                        )
                    outcome = self._replan(task, world, last_obs, counts, events, decision.reason)
                    if outcome is None:
                        return finish(SolveStatus.NO_PLAN, tuple(executed), "re-plan failed")
                    state, queue, counts = outcome
                    plan = (*executed, *queue)
                    last_obs = None
                    continue
                return finish(
                    SolveStatus.MOTION_FAILED,
                    plan,
                    f"action {acted.record.index} ({action.cube} {action.from_cell}->"
                    f"{action.to_cell}) failed after {len(acted.record.attempts)} attempt(s): "
                    f"{decision.reason}",
                )
            # the end: a fresh look, since a cube may have moved after the last check
            final = _look(world, lambda o: task.goal_satisfied(o.placement()))
            if task.goal_satisfied(final.placement()):
                return finish(SolveStatus.SUCCESS, plan)
            events.append(
                ExecutiveEvent(
                    world.sim_time, "mismatch", "the observed final state misses the goal"
                )
            )
            if counts.replans >= ex.max_replans or final.held is not None:
                return finish(
                    SolveStatus.MOTION_FAILED, plan, "the observed final state misses the goal"
                )
            outcome = self._replan(task, world, final, counts, events, "the goal is not reached")
            if outcome is None:
                return finish(SolveStatus.NO_PLAN, tuple(executed), "re-plan failed")
            state, queue, counts = outcome
            plan = (*executed, *queue)
            last_obs = None

    def _replan(
        self,
        task: Task,
        world: World,
        obs: Observation | None,
        counts: _Counts,
        events: list[ExecutiveEvent],
        why: str,
    ) -> tuple[dict[str, Cell], list[PickPlace], _Counts] | None:
        """Plan ``task`` again from the observed state; (state, actions, counts) or None."""
        if obs is None or set(obs.placement()) != set(task.start):
            obs = _look(world, lambda o: set(o.placement()) == set(task.start))
        observed = obs.placement()
        if set(observed) != set(task.start):
            return None  # a cube stands on no cell: no start state to plan from
        counts = replace(counts, replans=counts.replans + 1)
        result, counts = self._plan(replace(task, start=observed), counts)
        if result.status != PlanStatus.SOLVED:
            return None
        events.append(
            ExecutiveEvent(world.sim_time, "replanned", f"{why}: {len(result.actions)} actions")
        )
        return observed, list(result.actions), counts

    def _rescue(
        self,
        world: World,
        expected: Mapping[str, Cell],
        records: list[ActionRecord],
        rng: np.random.Generator,
        events: list[ExecutiveEvent],
    ) -> Observation | None:
        """Put every cube that stands on no cell back on one (its expected cell if free, else
        the nearest free one); the observation after (a plan can start from it), or None if a
        cube could not be put back."""
        for _ in range(len(expected)):
            obs = world.observe()
            placed = obs.placement()
            off = [k for k in expected if k not in placed and k != obs.held]
            if not off:
                return obs
            cube = off[0]  # one at a time: each rescue moves things
            near = {cube: _nearest_cell(world, obs.cubes[cube].pos)}
            covered = [c for k, c in obs.partial if k != cube]
            found = rescues([cube], expected, placed, world.config.cells, near, covered)
            if not found:
                return None
            action = found[0]
            after = {**placed, action.cube: action.to_cell}
            acted = self._act(world, action, after, len(records), obs, rng, events)
            records.append(acted.record)
            decision = acted.decision
            if decision.next is Next.CLEAR:
                if not self._clear(world, action.cube, decision, records, rng, events):
                    return None
            elif decision.next is Next.ABORT:
                return None
            else:
                events.append(
                    ExecutiveEvent(
                        world.sim_time, "rescued", f"{action.cube} put back on {action.to_cell}"
                    )
                )
        return None

    def _clear(
        self,
        world: World,
        stuck: str,
        decision: Decision,
        records: list[ActionRecord],
        rng: np.random.Generator,
        events: list[ExecutiveEvent],
    ) -> bool:
        """Move ``decision.blocker`` away from the cube ``stuck`` (a cube its gripper cannot get
        around, or that the held cube touches where it stands: set down first); whether it
        worked."""
        if decision.set_down and world.held is not None:
            if world.release().status.value != "success":
                return False
        obs = world.observe()
        placed = obs.placement()
        assert decision.blocker is not None
        near = placed.get(stuck) or _nearest_cell(world, obs.cubes[stuck].pos)
        covered = [c for _, c in obs.partial]
        action = clear_cell(placed, world.config.cells, decision.blocker, near, covered)
        if action is None:
            return False
        after = {**placed, action.cube: action.to_cell}
        acted = self._act(world, action, after, len(records), obs, rng, events)
        records.append(acted.record)
        if acted.decision.next is not Next.DONE:
            return False
        events.append(ExecutiveEvent(world.sim_time, "cleared", f"{decision.reason}: {action}"))
        return True


#: Looks the executive takes in all when an observation surprises it (noisy perception).
LOOKS = 3


def _look(world: World, expected: Callable[[Observation], bool]) -> Observation:
    """An observation; when it is not what ``expected`` accepts, up to :data:`LOOKS` - 1 more
    looks, the first accepted one returned (else the last): a surprise is acted on only if it
    persists, which noise in the observed poses does not."""
    obs = world.observe()
    for _ in range(LOOKS - 1):
        if expected(obs):
            break
        obs = world.observe()
    return obs


def _nearest_cell(world: World, pos: np.ndarray) -> Cell:
    """The grid cell whose centre is nearest ``pos`` (XY)."""
    cells = world.config.cells
    return min(cells, key=lambda c: float(np.hypot(*(world.cell_centre(c) - pos[:2]))))


def _note_failure(events: list[ExecutiveEvent], world: World, move: MovementRecord) -> None:
    """Log a failed movement as an event (the executive noticed it)."""
    kind = {
        MovementStatus.DROPPED: "dropped",
        MovementStatus.COLLISION: "collision",
        MovementStatus.GOAL_INFEASIBLE: "goal_infeasible",
    }.get(move.status, "failed")
    events.append(ExecutiveEvent(world.sim_time, kind, f"{move.kind}: {move.message}"))
