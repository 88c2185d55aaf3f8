"""Executing a joint path in the physics: tracking, watching contacts, detecting a drop.

:class:`ExecutionMixin` is the part of :class:`~dmptamp.sim.world.World` that steps MuJoCo:
:meth:`~dmptamp.sim.world.World.execute` and the stepping loop under it, on the pure rules of
:mod:`dmptamp.sim.execution` (the servo references, which contacts end a movement).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from dmptamp.errors import SimError
from dmptamp.sim.config import SimSettings
from dmptamp.sim.execution import ContactRoles, tracking_reference, unexpected_contact
from dmptamp.sim.gripper import Gripper
from dmptamp.sim.render import Recorder
from dmptamp.sim.results import ExecutionResult, Status
from dmptamp.sim.validation import PICK_ZONE, CheckContext, Checker

START_TOLERANCE = 0.05  # largest joint distance of a trajectory's first waypoint from q [rad]
SLIP_EVERY = 5  # control updates between two slip checks of a held cube during a movement


class ExecutionMixin:
    """:meth:`execute` and the physics stepping under it (a part of
    :class:`~dmptamp.sim.world.World`, which sets what is declared here)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    settings: SimSettings
    checker: Checker
    gripper: Gripper
    cube_names: tuple[str, ...]
    on_control: Callable[[float], None] | None
    _arm_qpos: np.ndarray
    _arm_act: np.ndarray
    _kp: np.ndarray
    _kd: np.ndarray
    _tcp: int
    _cube_body: dict[str, int]
    _cube_geom: dict[str, int]
    _roles: ContactRoles
    _recorder: Recorder | None
    _version: int
    _track_err: float
    _pick_target: str | None
    _released: str | None
    _against: tuple[int, ...]

    if TYPE_CHECKING:  # the world's own

        @property
        def q(self) -> np.ndarray: ...

        @property
        def held(self) -> str | None: ...

        def render_array(
            self, camera: str = "overview", width: int = 640, height: int = 480
        ) -> np.ndarray: ...

        def check_context(self, *, released: str | None = None) -> CheckContext: ...

    def _advance(
        self, n_steps: int, ctrls: np.ndarray | None = None, refs: np.ndarray | None = None
    ) -> tuple[int, int] | None:
        """Step the physics ``n_steps`` times, one control update every ``control_dt``.

        Args:
            n_steps: Physics steps.
            ctrls: Arm servo targets, one row per control update, shape (k, 6) [rad]; with them
                the contacts are watched and the first unexpected one (robot vs table or cubes,
                held cube vs other cubes) stops the stepping and is returned.
            refs: Reference joints of each control update, shape (k, 6) [rad], for the tracking
                error (``self._track_err``).
        """
        m, d = self.model, self.data
        self._version += 1
        per = max(1, round(self.settings.control_dt / self.settings.timestep))
        done = 0
        k = 0
        track = 0.0
        while done < n_steps:
            if ctrls is not None:
                d.ctrl[self._arm_act] = ctrls[min(k, len(ctrls) - 1)]
            n = min(per, n_steps - done)
            mujoco.mj_step(m, d, nstep=n)
            done += n
            if refs is not None:
                err = float(np.abs(d.qpos[self._arm_qpos] - refs[min(k, len(refs) - 1)]).max())
                track = max(track, err)
            k += 1
            if self._recorder is not None:
                self._recorder.maybe_capture(self.render_array, d.time)
            if ctrls is not None:
                self._control_update(d.time)
            if ctrls is not None and d.ncon:
                hit = self._unexpected_contact()
                if hit is not None:
                    if refs is not None:
                        self._track_err = track
                    return hit
            if ctrls is not None and self.held is not None and k % SLIP_EVERY == 0:
                if self.gripper.slip() > self.settings.slip_tolerance:
                    break  # the held cube is falling: stop here (execute reports DROPPED)
        if refs is not None:
            self._track_err = track
        return None

    def _control_update(self, t: float) -> None:
        """After each control update of a movement, at simulated time ``t`` [s]: calls
        ``on_control``, if set. A subclass that acts during movements overrides this instead of
        setting ``on_control`` to a bound method of its own, which would put the world in a
        reference cycle (freed only by the cyclic garbage collector, whenever that runs)."""
        if self.on_control is not None:
            self.on_control(t)

    def _tip_offset(self, cube: str) -> float:
        """XY distance of the TCP from a cube's centre [m]."""
        tip = self.data.site_xpos[self._tcp]
        pos = self.data.xpos[self._cube_body[cube]]
        return math.hypot(tip[0] - pos[0], tip[1] - pos[1])

    def _unexpected_contact(self) -> tuple[int, int] | None:
        """First contact that ends a movement (:func:`dmptamp.sim.execution.unexpected_contact`)."""
        d = self.data
        names = self.cube_names
        held = -2 if self.held is None else names.index(self.held)
        target = -2 if self._pick_target is None else names.index(self._pick_target)
        released = names.index(self._released) if self._in_release_zone() else -2
        # the slide zone is asked only when there is something to slide along (rarely)
        against = self._against if self._against and self._in_slide_zone() else ()
        return unexpected_contact(
            d.contact.geom[: d.ncon], self._roles, held, target, released, against
        )

    def _in_release_zone(self) -> bool:
        """Whether the TCP is within :data:`PICK_ZONE` of the cube just released (the open
        gripper may still touch it there)."""
        return self._released is not None and self._tip_offset(self._released) < PICK_ZONE

    def _in_lift_square(self) -> bool:
        """Whether the held cube's centre is inside the square it was lifted from (the checker's
        lift square)."""
        lift = self.gripper.state.grasp_xy
        if self.held is None or lift is None:
            return False
        pos = self.data.xpos[self._cube_body[self.held]]
        off = max(abs(pos[0] - lift[0]), abs(pos[1] - lift[1]))
        return off < self.checker.zone_half

    def _in_slide_zone(self) -> bool:
        """Whether the held cube and the gripper may slide along the cubes they stood against
        (the checker's rule): the held cube in its lift square, or with no cube held the TCP in
        the zone of the cube just released."""
        if self.held is not None:
            return self._in_lift_square()
        return self._in_release_zone()

    def _slide_cubes(self) -> tuple[int, ...]:
        """The cubes the held cube or the gripper may slide up along now, by index: those the
        checker lets them slide along (within its margin: docs/sim.md) and those they touch,
        in their zone (:meth:`_in_slide_zone`); () outside it."""
        if not self._in_slide_zone():
            return ()
        names = self.cube_names
        ctx = self.check_context(released=self._released)
        found = {names.index(n) for n in self.checker.slides_along(ctx)}
        d = self.data
        geoms = d.contact.geom[: d.ncon]
        cube = self._roles.cube_index[geoms]
        robot = self._roles.robot[geoms]
        held = -2 if self.held is None else names.index(self.held)
        for (a, b), (ra, rb) in zip(cube.tolist(), robot.tolist(), strict=True):
            if a == held or ra:
                found.add(b)
            if b == held or rb:
                found.add(a)
        return tuple(sorted(found - {held, -1}))

    def execute(
        self,
        qs: np.ndarray,
        duration: float = 2.0,
        *,
        times: np.ndarray | None = None,
        pick_target: str | None = None,
        released: str | None = None,
    ) -> ExecutionResult:
        """Track a validated joint trajectory in the physics, then settle.

        Without ``times`` the waypoints are spread evenly over ``duration`` (the DMP's path does
        not depend on its duration); with ``times`` (e.g. a time-optimal parameterisation) each
        waypoint is reached at its time stamp and ``duration`` is ignored. The servos get
        ``q_ref + (kd/kp) q̇_ref`` so that their damping does not lag the reference. A collision
        stops the arm where it is; a held cube that moves relative to the TCP by more than
        ``slip_tolerance`` is reported as DROPPED.

        Args:
            qs: Joint trajectory, shape (n, 6) [rad], starting at the current joints.
            duration: Execution time [s], without ``times``.
            times: Time stamps of the waypoints from 0, strictly increasing, shape (n,) [s].
            pick_target: The cube this movement approaches (its contact with the gripper is not
                a collision).
            released: The cube just released: its contact with the gripper is not a collision
                while the TCP is within 15 mm of its centre (XY), as in :meth:`validate`.

        Returns:
            :class:`~dmptamp.sim.results.ExecutionResult`.
        """
        t0 = time.perf_counter()
        sim0 = self.data.time
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != 6 or len(qs) < 2 or not np.isfinite(qs).all():
            return ExecutionResult(Status.INVALID_INPUT, 0.0, 0.0, f"qs (n>=2, 6), got {qs.shape}")
        if times is not None:
            t_way = np.asarray(times, dtype=float)
            if t_way.shape != (len(qs),) or t_way[0] != 0.0 or (np.diff(t_way) < 0).any():
                return ExecutionResult(
                    Status.INVALID_INPUT, 0.0, 0.0,
                    f"times must be ({len(qs)},), from 0, non-decreasing",
                )  # fmt: skip
            # waypoints that share a time stamp repeat each other: keep the first of each
            keep = np.r_[True, np.diff(t_way) > 0]
            qs, t_way = qs[keep], t_way[keep]
            duration = float(t_way[-1])
        elif not duration > 0:
            return ExecutionResult(Status.INVALID_INPUT, 0.0, 0.0, f"duration {duration} <= 0")
        else:
            t_way = np.linspace(0.0, duration, len(qs))
        if np.abs(qs[0] - self.q).max() > START_TOLERANCE:
            return ExecutionResult(
                Status.START_MISMATCH,
                0.0,
                0.0,
                f"trajectory starts {np.abs(qs[0] - self.q).max():.3f} rad from the current joints",
            )
        for name in (pick_target, released):
            if name is not None and name not in self._cube_geom:
                raise SimError(f"unknown cube {name!r}; cubes: {', '.join(self.cube_names)}")
        st = self.settings
        if duration == 0.0:  # a path that does not move: hold and settle
            qs, t_way, duration = np.stack([qs[0], qs[0]]), np.array([0.0, st.control_dt]), 0.0
        ref, ctrl = tracking_reference(qs, t_way, st.control_dt, self._kd / self._kp)
        self._pick_target = pick_target
        self._released = released
        self._against = self._slide_cubes()
        hit = self._advance(max(1, round(duration / st.timestep)), ctrl, ref)
        self._pick_target = None
        self._released = None
        self._against = ()
        if hit is None and self.held is not None and self.gripper.slip() > st.slip_tolerance:
            self.data.ctrl[self._arm_act] = self.q  # dropped on the way: stop where the arm is
        elif hit is None:
            self.data.ctrl[self._arm_act] = qs[-1]
        if hit is not None:
            self.data.ctrl[self._arm_act] = self.q
            self._advance(round(st.settle_time / st.timestep))
            dropped = self._dropped(time.perf_counter() - t0, self.data.time - sim0)
            if dropped is not None:
                return dropped
            pair = (self.checker.label(hit[0]), self.checker.label(hit[1]))
            return ExecutionResult(
                Status.COLLISION,
                time.perf_counter() - t0,
                self.data.time - sim0,
                f"{pair[0]} touched {pair[1]}",
                pair,
                self._track_err,
            )
        self._advance(round(st.settle_time / st.timestep))
        wall = time.perf_counter() - t0
        sim = self.data.time - sim0
        dropped = self._dropped(wall, sim)
        if dropped is not None:
            return dropped
        err = np.abs(self.q - qs[-1]).max()
        if err > st.tracking_tolerance:
            return ExecutionResult(
                Status.TRACKING_ERROR,
                wall,
                sim,
                f"joint error {err:.3f} rad at the end",
                tracking_error=self._track_err,
            )
        return ExecutionResult(Status.SUCCESS, wall, sim, tracking_error=self._track_err)

    def _dropped(self, wall: float, sim: float) -> ExecutionResult | None:
        """DROPPED if the held cube moved in the gripper or left the pads (the grasp is then
        forgotten), else None."""
        if self.held is None:
            return None
        slip = self.gripper.slip()
        if slip <= self.settings.slip_tolerance and self.gripper.pads_touch(self.held):
            return None
        cube = self.held
        self.gripper.forget()
        return ExecutionResult(
            Status.DROPPED, wall, sim, f"{cube} moved {slip * 1000:.1f} mm in the gripper",
            tracking_error=self._track_err,
        )  # fmt: skip
