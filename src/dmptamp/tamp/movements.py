"""One movement, grounded and run: from its goal to a validated joint path, timed, measured,
executed and gripped (design.md §8 steps 1–4).

Per movement:

1. its goal from the observation (a pick's from the cube's observed pose, a place's from the
   target cell at the height the cube sits in the gripper: :mod:`dmptamp.sim.motions`);
2. the obstacles encoded into the shape inputs (r_c, r_L) (:mod:`dmptamp.tamp.encode`), and for
   the ``qp`` source the corridor's whole obstacle profile;
3. the shapes tried in order (:mod:`dmptamp.tamp.shapes`), each rolled out, solved by IK and
   validated; for the policy's own shapes all of this is one compiled call per batch
   (``World.ground``, :mod:`dmptamp.sim.movement`): the requested shape first, then, if it is
   not valid, its fallbacks together; the call times its stages itself. Other sources' weights
   are rolled out here and go through the same call as Cartesian paths;
4. when no shape is valid, the goal configuration itself is checked once (so that no later
   attempt retries shapes that cannot succeed);
5. the path timed time-optimally (:mod:`dmptamp.timing`), its quality measured, executed, and the
   gripper closed or opened.

:class:`Grounder` does this for :class:`~dmptamp.tamp.executive.DmpTampSolver`; it holds no
state between movements beyond the policy's packed arrays.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from dmptamp.geometry import fold_yaw
from dmptamp.symbolic.task import Cell
from dmptamp.tamp.config import TampConfig
from dmptamp.tamp.encode import (
    MovementInputs,
    MovementKind,
    encode_pick,
    encode_place,
    encode_place_arrays,
    movement_corridor,
)
from dmptamp.tamp.records import MovementRecord, MovementStatus, ShapeTried, StageTimer
from dmptamp.tamp.shapes import (
    IndependentSource,
    ShapeCandidate,
    ShapeSource,
    fallback_shapes,
    nearest_trained,
)
from dmptamp.timing import parameterize

if TYPE_CHECKING:
    from dmptamp.shapes.qp import Corridor
    from dmptamp.sim import Observation, World
    from dmptamp.sim.motions import Motion
    from dmptamp.sim.movement import PackedModel
    from dmptamp.sim.results import Grounding

log = logging.getLogger(__name__)

#: XY distance [m] of the TCP from a cube under which that cube counts as just released (the open
#: gripper still surrounds it); the simulator then allows contacts with it near the start.
RELEASE_ZONE = 0.014
#: What the open pads keep from a straddled cube's side before they must be above it, for the
#: ``qp`` shapes' corridor [m].
PAD_SIDE_MARGIN = 0.005


def _released(obs: Observation, cube: str) -> str | None:
    """The cube just placed, if the open gripper still surrounds it: the first other cube whose
    centre is within :data:`RELEASE_ZONE` of the tip (XY)."""
    x, y = float(obs.tip[0]), float(obs.tip[1])
    arrays = obs.arrays
    if arrays is not None:  # one conversion, then plain floats (a few cubes)
        pairs = zip(arrays.names, arrays.pos.tolist(), strict=True)
        return next(
            (n for n, p in pairs if n != cube and math.hypot(p[0] - x, p[1] - y) < RELEASE_ZONE),
            None,
        )
    return next(
        (
            name
            for name, p in obs.cubes.items()
            if name != cube and math.hypot(p.pos[0] - x, p.pos[1] - y) < RELEASE_ZONE
        ),
        None,
    )


def min_jerk_line(start: np.ndarray, goal: np.ndarray, n_steps: int = 200) -> np.ndarray:
    """Straight minimum-jerk path (Flash & Hogan 1985), shape (n_steps, 3) [m].

    Used for movements whose start lies (almost) straight above the goal: the DMP's roto-dilatation
    needs a horizontal direction, and a vertical line is the natural shape there.
    """
    sigma = np.linspace(0.0, 1.0, n_steps)[:, None]
    blend = 10 * sigma**3 - 15 * sigma**4 + 6 * sigma**5
    return np.asarray(start, float) + blend * (np.asarray(goal, float) - np.asarray(start, float))


def _goal_problem(
    world: World, obs: Observation, goal: np.ndarray, yaw: float, motion: Motion
) -> tuple[tuple[str, str] | None, str] | None:
    """Why the goal configuration of a movement is itself infeasible, or None if it is not:
    ``(colliding pair, explanation)``, the pair None when the goal is out of reach. Asked once,
    after every shape failed, so that no later attempt tries the same shapes again."""
    from dmptamp.sim import Status
    from dmptamp.sim.motions import check_motion

    ik = world.ik(np.asarray(goal, float)[None], yaw, q_start=obs.q)
    if ik.status is not Status.SUCCESS:
        return None, f"the goal is out of reach ({ik.message})"
    val = check_motion(world, ik.qs, motion)
    if val.status is Status.COLLISION and val.bodies is not None:
        return val.bodies, f"the goal configuration collides: {val.bodies[0]} hits {val.bodies[1]}"
    return None


@dataclass(frozen=True)
class _Grounding:
    """A movement's joint path (None if no shape gave one) and the shapes tried on the way."""

    qs: np.ndarray | None
    tried: tuple[ShapeTried, ...]
    inputs: tuple[float, float] | None
    clipped: bool


class Grounder:
    """Grounds and runs the pick and place movements of
    :class:`~dmptamp.tamp.executive.DmpTampSolver`'s actions.

    Args:
        shapes: Where the movements' weights come from.
        config: Encoder and executive settings.
    """

    def __init__(self, shapes: ShapeSource, config: TampConfig) -> None:
        self.shapes = shapes
        self.config = config
        self._packed_model: PackedModel | None = None
        self._ground_motion: Any = None  # dmptamp.sim.motions.ground_motion, imported on first use

    # ----------------------------------------------------------------------------- shapes
    def _packed(self) -> PackedModel | None:
        """The shape source's policy's arrays for the simulator's compiled movement path,
        packed once; None for a policy without ``inference_arrays`` (its shapes are then rolled
        out here)."""
        policy = self.shapes.policy
        if self._packed_model is None and hasattr(policy, "inference_arrays"):
            from dmptamp.sim.movement import pack_model

            self._packed_model = pack_model(policy.inference_arrays())
        return self._packed_model

    def _ground(
        self,
        world: World,
        obs: Observation,
        goal: np.ndarray,
        yaws: tuple[float, float],
        inputs: MovementInputs | None,
        motion: Motion,
        timer: StageTimer,
        corridor: Corridor | None = None,
    ) -> _Grounding:
        """A validated joint path for one movement: the requested shape, then its fallbacks.

        The requested shape goes to the simulator alone (it is valid almost always); if it is
        not, the remaining fallbacks go in one batch. Each batch is one compiled call that
        rolls the policy's shapes out, solves IK and validates (:meth:`World.ground`), its
        stages timed inside; the call's own cost counts as validation.
        """
        start = np.asarray(obs.tip, float)
        if inputs is None:
            line = ShapeCandidate(math.nan, math.nan)
            batches: Iterator[tuple[list[ShapeCandidate], list[np.ndarray] | None]] = iter(
                [([line], None)]
            )
        elif self._fast_path():
            batches = self._policy_batches(inputs)
        else:
            batches = self._source_batches(inputs, start, goal, corridor, timer)
        tried: list[ShapeTried] = []
        clipped = False
        for batch, thetas in batches:
            grounding = self._try(world, start, goal, yaws, batch, thetas, motion, obs.q, timer)
            for shape, outcome in zip(batch, grounding.outcomes, strict=False):
                shape_inputs = None if math.isnan(shape.rc) else shape.inputs
                source = shape.source if shape_inputs is not None else ""
                clipped = clipped or shape.clipped
                if outcome.status.value == "success":
                    tried.append(ShapeTried(shape_inputs, "success", source=source))
                    assert grounding.qs is not None
                    return _Grounding(grounding.qs, tuple(tried), shape_inputs, clipped)
                message = outcome.message if outcome.status.value == "ik_failed" else ""
                tried.append(
                    ShapeTried(
                        shape_inputs,
                        outcome.status.value,
                        outcome.step,
                        outcome.bodies,
                        message,
                        source,
                    )
                )
                log.info("%s: shape %s: %s", motion.kind.value, shape_inputs, outcome.message)
        requested = None if inputs is None else (inputs.rc, inputs.rl)
        return _Grounding(None, tuple(tried), requested, clipped)

    def _fast_path(self) -> bool:
        """Whether the shapes are rolled out inside the simulator's compiled call: a source whose
        weights are its policy's prediction (``policy``, ``independent``), the policy exporting
        its arrays, with trained r_L only."""
        return (
            type(self.shapes) in (ShapeSource, IndependentSource)
            and not self.shapes.continuous_rl
            and (self._packed_model or self._packed()) is not None
        )

    def _policy_batches(
        self, inputs: MovementInputs
    ) -> Iterator[tuple[list[ShapeCandidate], list[np.ndarray] | None]]:
        """The request alone (it is valid almost always), then the rest of
        :func:`~dmptamp.tamp.shapes.fallback_shapes` in one batch; the policy's weights are
        computed inside the compiled call."""
        ex = self.config.executive
        lo, hi = self.shapes.rc_range
        rl = nearest_trained(inputs.rl, self.shapes.trained_rl)
        name = self.shapes.name
        clipped = not lo <= inputs.rc <= hi
        yield [ShapeCandidate(min(max(inputs.rc, lo), hi), rl, clipped, name)], None
        rest = fallback_shapes(
            inputs.rc,
            rl,
            trained_rl=self.shapes.trained_rl,
            rc_range=self.shapes.rc_range,
            rc_step=ex.rc_step,
            n_rc_steps=ex.n_rc_steps,
        )
        batch = [replace(shape, source=name) for shape in list(rest)[1:]]
        if batch:
            yield batch, None

    def _source_batches(
        self,
        inputs: MovementInputs,
        start: np.ndarray,
        goal: np.ndarray,
        corridor: Corridor | None,
        timer: StageTimer,
    ) -> Iterator[tuple[list[ShapeCandidate], list[np.ndarray] | None]]:
        """The shape source's candidates with their weights: the first alone, then the rest in
        one batch (the source's time counts as the policy stage)."""
        ex = self.config.executive
        candidates = self.shapes.candidates(
            inputs.rc,
            inputs.rl,
            start=start,
            goal=goal,
            corridor=corridor,
            rc_step=ex.rc_step,
            n_rc_steps=ex.n_rc_steps,
        )
        with timer("policy"):
            first = next(candidates, None)
        if first is None:
            return
        yield [first[0]], [first[1]]
        with timer("policy"):
            rest = list(candidates)
        if rest:
            yield [shape for shape, _ in rest], [theta for _, theta in rest]

    def _try(
        self,
        world: World,
        start: np.ndarray,
        goal: np.ndarray,
        yaws: tuple[float, float],
        batch: list[ShapeCandidate],
        thetas: list[np.ndarray] | None,
        motion: Motion,
        q_start: np.ndarray,
        timer: StageTimer,
    ) -> Grounding:
        """One :func:`~dmptamp.sim.motions.ground_motion` call for ``batch``, its stage times
        added to ``timer``: the shapes rolled out inside it from the policy's arrays
        (``thetas`` None), or rolled out here from the given weights."""
        ground_motion = self._ground_motion
        if ground_motion is None:
            from dmptamp.sim.motions import ground_motion

            self._ground_motion = ground_motion
        check = self.config.executive.check_collisions
        if thetas is None:
            t0 = time.perf_counter()
            grounding = ground_motion(
                world, motion, start, goal, yaws, shapes=[(s.rc, s.rl) for s in batch],
                model=self._packed_model, q_start=q_start, check=check,
            )  # fmt: skip
        else:
            with timer("rollout"):
                paths = np.stack(
                    [
                        self.shapes.policy.rollout_positions(s.rc, s.rl, start, goal, theta=theta)
                        for s, theta in zip(batch, thetas, strict=True)
                    ]
                )
            t0 = time.perf_counter()
            grounding = ground_motion(
                world, motion, start, goal, yaws, paths=paths, q_start=q_start, check=check
            )
        wall = time.perf_counter() - t0
        stages = grounding.stages
        timer.seconds["policy"] += stages.policy
        timer.seconds["rollout"] += stages.rollout
        timer.seconds["ik"] += stages.ik
        rest = max(wall - stages.total, 0.0)
        timer.seconds["validate" if check else "ik"] += stages.validate + rest
        return grounding

    def _move(
        self,
        world: World,
        obs: Observation,
        goal: np.ndarray,
        yaws: tuple[float, float],
        inputs: MovementInputs | None,
        kind: str,
        motion: Motion,
        timer: StageTimer,
        l_d: float,
        corridor: Corridor | None = None,
    ) -> MovementRecord:
        """Ground, time, measure, execute and grip one movement (``l_d``: its horizontal
        start-goal distance [m]); its record."""
        from dmptamp.sim.motions import motion_quality, perform

        ground = self._ground(world, obs, goal, yaws, inputs, motion, timer, corridor)
        record = MovementRecord(
            kind=kind,
            status=MovementStatus.SUCCESS,
            inputs=ground.inputs,
            l_d=l_d,
            shapes_tried=ground.tried,
            obstacles=() if inputs is None else inputs.obstacles,
            clipped=ground.clipped,
        )
        if ground.qs is None:
            message = f"none of {len(ground.tried)} shapes gave a valid trajectory"
            with timer("validate"):
                problem = _goal_problem(world, obs, goal, yaws[1], motion)
            if problem is not None:
                pair, why = problem
                return replace(
                    record,
                    status=MovementStatus.GOAL_INFEASIBLE,
                    message=f"{message}: {why}",
                    goal_collision=pair,
                )
            return replace(record, status=MovementStatus.NO_VALID_SHAPE, message=message)
        ex = self.config.executive
        with timer("timing"):
            timed = parameterize(ground.qs)
        with timer("metrics"):
            record = replace(record, quality=motion_quality(world, ground.qs, timed, motion))
        times = timed.waypoint_times if ex.timing == "optimal" else None
        with timer("execute"):
            done = perform(world, ground.qs, motion, duration=ex.move_duration, times=times)
        if done.ok:
            return record
        if done.stage == "release":
            status, message = MovementStatus.RELEASE_FAILED, f"release: {done.status.value}"
        else:
            status, message = MovementStatus(done.status.value), done.message
        return replace(record, status=status, message=message)

    # ----------------------------------------------------------------------------- movements
    def pick(
        self,
        world: World,
        obs: Observation,
        cube: str,
        yaw_now: float,
        timer: StageTimer,
        yaw_offset: float = 0.0,
    ) -> tuple[MovementRecord, float]:
        from dmptamp.sim.motions import Motion, pick_goal

        enc = self.config.encoder
        pose = obs.cubes[cube]
        start = np.asarray(obs.tip, float)
        goal = pick_goal(world, pose, cube)
        yaw_goal = fold_yaw(float(pose.yaw)) + yaw_offset
        with timer("encode"):
            l_d = math.hypot(goal[0] - start[0], goal[1] - start[1])
            inputs = (
                encode_pick(start, goal, float(pose.height), config=enc)
                if l_d >= enc.min_horizontal
                else None
            )
        released = _released(obs, cube)
        motion = Motion.pick(cube, released)
        kind = MovementKind.PICK.value
        corridor = None
        if self.shapes.needs_corridor:
            from dmptamp.sim.config import GRIPPER_OPENING
            from dmptamp.sim.gripper import open_pad_reach

            with timer("encode"):
                corridor = movement_corridor(
                    obs.cubes,
                    moving=None,
                    straddled=(released, cube),
                    reach=open_pad_reach(world.settings),
                    gap=max(0.0, (GRIPPER_OPENING - float(pose.size)) / 2 - PAD_SIDE_MARGIN),
                    clearance=self.config.executive.qp_clearance,
                    table=world.table_height,
                    config=enc,
                )
        record = self._move(
            world, obs, goal, (yaw_now, yaw_goal), inputs, kind, motion, timer, l_d, corridor
        )
        record = replace(record, yaw_offset=yaw_offset) if yaw_offset else record
        return record, (yaw_goal if record.ok else yaw_now)

    def place(
        self,
        world: World,
        obs: Observation,
        cube: str,
        to_cell: Cell,
        yaw_now: float,
        timer: StageTimer,
        rng: np.random.Generator,
        yaw_offset: float = 0.0,
        raise_m: float = 0.0,
    ) -> tuple[MovementRecord, float]:
        from dmptamp.sim.motions import Motion, place_goal

        enc = self.config.encoder
        held = obs.cubes[cube]
        start = np.asarray(obs.tip, float)
        goal = place_goal(world, to_cell, float(held.height))
        if raise_m:
            goal[2] += raise_m
        # turn the cube back onto the grid: its yaw relative to the gripper is kept.
        yaw_goal = yaw_now - fold_yaw(float(held.yaw)) + yaw_offset
        with timer("encode"):
            l_d = math.hypot(goal[0] - start[0], goal[1] - start[1])
            arrays = obs.arrays
            if l_d < enc.min_horizontal:
                inputs = None
            elif arrays is not None and not enc.continuous_rl:  # one compiled pass
                inputs = encode_place_arrays(
                    start, goal, arrays.names, arrays.corners, arrays.heights,
                    arrays.names.index(cube), rng, trained_rl=self.shapes.trained_rl, config=enc,
                )  # fmt: skip
            else:
                others = {k: v for k, v in obs.cubes.items() if k != cube}
                inputs = encode_place(
                    start,
                    goal,
                    {k: np.asarray(v.corners) for k, v in others.items()},
                    {k: float(v.height) for k, v in others.items()},
                    rng,
                    trained_rl=self.shapes.trained_rl,
                    config=enc,
                )
        kind = inputs.kind.value if inputs else MovementKind.PLACE_FREE.value
        motion = Motion.place(cube, to_cell)
        corridor = None
        if self.shapes.needs_corridor:
            with timer("encode"):
                corridor = movement_corridor(
                    obs.cubes,
                    moving=cube,
                    straddled=(),
                    reach=float(start[2]) - (float(held.pos[2]) - float(held.height) / 2),
                    gap=0.0,
                    clearance=self.config.executive.qp_clearance,
                    table=world.table_height,
                    config=enc,
                )
        record = self._move(
            world, obs, goal, (yaw_now, yaw_goal), inputs, kind, motion, timer, l_d, corridor
        )
        record = replace(record, yaw_offset=yaw_offset) if yaw_offset else record
        return record, (yaw_goal if record.ok else yaw_now)
