"""The simulated world: build, observe, solve IK, check, ground, execute, grasp and release,
snapshot and restore, render.

One :class:`World` owns the compiled *physics* model that is stepped and a
:class:`~dmptamp.sim.validation.Checker` on a checker copy of it for collision queries. It
solves IK through the registry of :mod:`dmptamp.sim.ik`. Three of its parts live in their own
modules, as mixins of the one object (each declares what of the world it reads):

* :mod:`dmptamp.sim.world_grounding`: :meth:`World.ground`, a movement's shapes tried in order,
  and the compiled movement path's address table and buffers;
* :mod:`dmptamp.sim.world_execution`: :meth:`World.execute` and the physics stepping under it;
* :mod:`dmptamp.sim.world_observation`: :meth:`World.observe` and its address table.

They are mixins rather than helper objects because they call back into the world (grounding
shape by shape goes through ``ik``, ``validate`` and ``check_context``; execution through
``on_control``, the recorder and the held cube) and share its mutable state (the physics
version, the grasp): as methods of the one object, a subclass's overrides
(:class:`dmptamp.sim.faults.FaultyWorld`) apply to them as before, with no back-references.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from dmptamp.errors import SceneError, SimError
from dmptamp.sim import scene
from dmptamp.sim.config import Cell, SceneConfig, SimSettings
from dmptamp.sim.execution import ContactRoles
from dmptamp.sim.gripper import GraspState, Gripper, grasp_height
from dmptamp.sim.ik import Arm, home_configuration, make_solver, unreachable_cells
from dmptamp.sim.kinematics import ur5e_fk
from dmptamp.sim.render import Offscreen, Recorder, write_mp4, write_png
from dmptamp.sim.results import GraspResult, IKResult, Status, ValidationResult
from dmptamp.sim.validation import CheckContext, Checker
from dmptamp.sim.world_execution import ExecutionMixin
from dmptamp.sim.world_grounding import GroundingMixin
from dmptamp.sim.world_observation import ObservationMixin

if TYPE_CHECKING:
    from dmptamp.symbolic.task import Task

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Snapshot:
    """Full physics state plus the world's bookkeeping (see :meth:`World.snapshot`)."""

    state: np.ndarray
    ctrl: np.ndarray
    grasp: GraspState
    eq_active: np.ndarray
    eq_data: np.ndarray

    @property
    def held(self) -> str | None:
        """The cube held at the snapshot."""
        return self.grasp.held


#: Compiled physics models kept, one per scene structure (:func:`dmptamp.sim.scene.structure_key`);
#: each holds the robot's meshes, about 44 MB.
MAX_COMPILED = 4
_compiled_models: OrderedDict[tuple[Hashable, SimSettings], mujoco.MjModel] = OrderedDict()


def _compiled(config: SceneConfig, settings: SimSettings) -> mujoco.MjModel:
    """A private physics model of a scene: a copy of the one compiled for its structure, with the
    cubes placed (:func:`dmptamp.sim.scene.place_cubes`).

    Compiling the robot's meshes takes most of a second and its model about 44 MB; copying it
    and placing the cubes a few tens of milliseconds. Scenes that differ only in where the cubes
    stand (every task of the ``standard`` experiment) share one compiled model; at most
    :data:`MAX_COMPILED` are kept, the least recently used dropped first, so a process that
    builds worlds of ever new scenes (the ``generalize`` experiment) holds a bounded number.
    """
    key = (scene.structure_key(config), settings)
    model = _compiled_models.get(key)
    if model is None:
        model = scene.build_spec(config, settings).compile()
        _compiled_models[key] = model
        while len(_compiled_models) > MAX_COMPILED:
            _compiled_models.popitem(last=False)
    else:
        _compiled_models.move_to_end(key)
    out = copy.deepcopy(model)
    scene.place_cubes(out, config)
    return out


class World(GroundingMixin, ExecutionMixin, ObservationMixin):
    """A UR5e + 2F-85 in front of a grid of cubes, simulated with MuJoCo.

    Args:
        config: The scene (default: design.md §2).
        settings: Physics and execution settings.

    Raises:
        SceneError: If a cell cannot be reached with a top-down grasp (the message names them).
    """

    def __init__(self, config: SceneConfig | None = None, settings: SimSettings | None = None):
        self.config = config if config is not None else SceneConfig()
        self.settings = settings if settings is not None else SimSettings()
        # a private copy: the world writes to its models (welds, the held-cube proxy)
        self.model = m = _compiled(self.config, self.settings)
        checker_model = scene.checker_model(m)
        self.data = mujoco.MjData(m)
        # views of the physics state kept at hand (MjData's arrays never move)
        self._site_xpos, self._site_xmat = self.data.site_xpos, self.data.site_xmat
        self._arm_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in scene.ARM_JOINTS])
        a = int(self._arm_qpos[0])
        contiguous = bool((self._arm_qpos == np.arange(a, a + 6)).all())
        self._arm_q: np.ndarray | _Gathered = (
            self.data.qpos[a : a + 6] if contiguous else _Gathered(self.data.qpos, self._arm_qpos)
        )
        self._arm_act = np.array([m.actuator(a).id for a in scene.ARM_ACTUATORS])
        self._grip_act = m.actuator(scene.GRIPPER_ACTUATOR).id
        self._tcp = m.site(scene.TCP_SITE).id
        self._flange = m.site(scene.FLANGE_SITE).id
        self._gripper_base = m.body(scene.GRIPPER_BASE).id
        self.joint_limits = m.jnt_range[[m.joint(j).id for j in scene.ARM_JOINTS]].copy()
        # kp and kd of the position servos (ur5e.xml: biasprm = 0, -kp, -kd).
        self._kp = -m.actuator_biasprm[self._arm_act, 1]
        self._kd = -m.actuator_biasprm[self._arm_act, 2]
        self.cube_names = tuple(c.name for c in self.config.cubes)
        self._cube_body = {n: m.body(n).id for n in self.cube_names}
        self._cube_bodies = np.array([self._cube_body[n] for n in self.cube_names])
        self._cube_sizes = np.array([c.size for c in self.config.cubes])
        self._cube_heights = np.array([c.height for c in self.config.cubes])
        self._cube_geom = {n: m.geom(n).id for n in self.cube_names}
        self._cube_qpos = {n: int(m.jnt_qposadr[m.joint(n + "_free").id]) for n in self.cube_names}
        self._cube_dof = {n: int(m.jnt_dofadr[m.joint(n + "_free").id]) for n in self.cube_names}
        self._table = m.geom(scene.TABLE).id
        robot_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith(scene.ARM_PREFIX)}
        collidable = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        cube_index = np.full(m.ngeom, -1)
        for i, name in enumerate(self.cube_names):
            cube_index[self._cube_geom[name]] = i
        self._roles = ContactRoles(
            robot=np.array(
                [bool(collidable[g]) and int(m.geom_bodyid[g]) in robot_bodies
                 for g in range(m.ngeom)]
            ),
            cube_index=cube_index,
            table=self._table,
            pads_left=frozenset(m.geom(g).id for g in scene.LEFT_PADS),
            pads_right=frozenset(m.geom(g).id for g in scene.RIGHT_PADS),
            cube_of_geom={g: n for n, g in self._cube_geom.items()},
        )  # fmt: skip
        self.gripper = Gripper(m, self.data, self._roles, self.settings)
        self._track_err = 0.0
        self._version = 0  # bumped whenever the physics state changes
        self._valid_ctx: tuple[tuple[int, str | None, Cell | None], CheckContext] | None = None
        self._recorder: Recorder | None = None
        #: Called with the simulated time after every control update of a movement (e.g. to
        #: inject faults, :mod:`dmptamp.sim.faults`); None for nothing.
        self.on_control: Callable[[float], None] | None = None
        self._offscreen = Offscreen(m)
        self._pick_target: str | None = None  # during execute: contacts with it are expected
        self._released: str | None = None  # during execute: allowed near the TCP
        self._against: tuple[int, ...] = ()  # during execute: the held cube, robot may touch them

        # Base and tool transforms (from the compiled model, not hard-coded).
        mujoco.mj_kinematics(m, self.data)
        base2world = np.eye(4)
        base2world[:3, 3] = [0.0, 0.0, self.config.table_height]
        flange2tcp = np.linalg.inv(self._site_pose(self._flange)) @ self._site_pose(self._tcp)
        self.arm = Arm(base2world, flange2tcp, self.joint_limits)
        self._ik = make_solver(self.settings.ik_solver, self.arm, self.settings)
        self._cells = self.config.cells
        self._cell_centres = np.array([self.config.cell_centre(c) for c in self._cells])
        self._cell_index = {c: i for i, c in enumerate(self._cells)}
        self.checker = Checker(
            m, checker_model, self.cube_names, self._cells, self._cell_centres,
            self.config.cell_square_side, self.settings.sweep_margin, flange2tcp, base2world,
        )  # fmt: skip
        bad = unreachable_cells(self.config, self.arm)
        if bad:
            raise SceneError(
                f"cells {', '.join(map(str, bad))} cannot be reached with a top-down grasp "
                f"(base at the origin, row 0 at x = {self.config.base_to_grid} m)"
            )
        self.home_q = home_configuration(self.arm, self.home_tip(), self._elbow_height)
        self._cube_index = {n: i for i, n in enumerate(self.cube_names)}
        self._setup_grounding(base2world, flange2tcp)
        self._setup_observation()
        self._reset_to_home()

    @classmethod
    def for_task(cls, task: Task, settings: SimSettings | None = None, **scene: Any) -> World:
        """A world in the start state of ``task``: its grid, its cubes in their start cells.

        Args:
            task: The task (``dmptamp.symbolic.Task``).
            settings: Physics and execution settings.
            **scene: Further :meth:`SceneConfig.from_cells` arguments (``cube_size``,
                ``cube_height``, ``cube_heights``, ``pitch_x``, ``pitch_y``, ``cell_offsets``,
                ``base_to_grid``, ``table_height``).
        """
        config = SceneConfig.from_cells(task.n_rows, task.n_cols, dict(task.start), **scene)
        return cls(config, settings)

    # -- construction helpers ---------------------------------------------------------------

    def _site_pose(self, site: int) -> np.ndarray:
        d = self.data
        T = np.eye(4)
        T[:3, :3] = d.site_xmat[site].reshape(3, 3)
        T[:3, 3] = d.site_xpos[site]
        return T

    def _elbow_height(self, q: np.ndarray) -> float:
        """Height of the forearm's origin (the elbow) with the arm at ``q`` [m]."""
        m, d = self.checker.model, self.checker.data
        d.qpos[self._arm_qpos] = q
        mujoco.mj_kinematics(m, d)
        return float(d.xpos[m.body(scene.ARM_PREFIX + "forearm_link").id][2])

    def home_tip(self) -> np.ndarray:
        """Home/ready TCP position: above the grid's centre, ``home_height`` over the table [m]."""
        xy = self._cell_centres.mean(axis=0)
        return np.array([xy[0], xy[1], self.config.table_height + self.settings.home_height])

    def _reset_to_home(self) -> None:
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self._arm_qpos] = self.home_q
        d.ctrl[self._arm_act] = self.home_q
        d.ctrl[self._grip_act] = 0.0
        mujoco.mj_forward(self.model, d)
        self._advance(round(0.3 / self.settings.timestep))

    # -- geometry ---------------------------------------------------------------------------

    def cell_centre(self, cell: Cell) -> np.ndarray:
        """World XY of a cell centre, offsets included, shape (2,) [m]."""
        i = self._cell_index.get(cell)
        return self.config.cell_centre(cell) if i is None else self._cell_centres[i].copy()

    @property
    def cell_square_side(self) -> float:
        """L̂ + 0.01: side of the square a cube must lie in to occupy a cell [m]."""
        return self.config.cell_square_side

    @property
    def table_height(self) -> float:
        """Height of the table top [m]."""
        return self.config.table_height

    @property
    def sim_time(self) -> float:
        """Simulated time since the world was built [s]."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """Current arm joints, shape (6,) [rad]."""
        return self._arm_q.copy()

    def tip_position(self) -> np.ndarray:
        """The TCP (between the pads, where a grasped cube's centre sits), shape (3,) [m]."""
        return self._site_xpos[self._tcp].copy()

    def held_offset(self) -> np.ndarray | None:
        """The held cube's centre minus the TCP, in world axes, shape (3,) [m], or None."""
        if self.held is None:
            return None
        return np.array(self.data.xpos[self._cube_body[self.held]]) - self.tip_position()

    def grasp_height(self, cube: str) -> float:
        """The TCP's height above the table at which to grasp ``cube`` [m]
        (:func:`dmptamp.sim.gripper.grasp_height`)."""
        spec = self.config.cubes[self.cube_names.index(cube)]
        return grasp_height(spec.size, spec.height, self.settings)

    def tip_yaw(self) -> float:
        """Current yaw of the gripper's closing axis from world Y about world Z [rad]."""
        r = self._site_xmat[self._flange].tolist()  # the closing axis is the first column
        return math.atan2(-r[0], r[3])

    def tcp_positions(self, qs: np.ndarray) -> np.ndarray:
        """The TCP at every configuration of a joint path (forward kinematics), shape (n, 3) [m]."""
        flange = self.arm.base2world @ ur5e_fk(np.asarray(qs, dtype=float))
        tcp: np.ndarray = (flange @ self.arm.flange2tcp)[:, :3, 3]
        return tcp

    # -- kinematics ---------------------------------------------------------------------------

    def ik(
        self, tips: np.ndarray, yaws: np.ndarray | float = 0.0, q_start: np.ndarray | None = None
    ) -> IKResult:
        """Joint trajectory for a top-down TCP trajectory, on one continuous branch.

        Args:
            tips: TCP positions, shape (n, 3) [m].
            yaws: Yaw of the closing axis from world Y, shape (n,) or a scalar [rad].
            q_start: Configuration the branch must start nearest, shape (6,) [rad]; default the
                current joints.

        Returns:
            :class:`~dmptamp.sim.results.IKResult`; on failure ``i_failed`` names the waypoint.
        """
        tips = np.asarray(tips, dtype=float)
        if tips.ndim != 2 or tips.shape[1] != 3 or len(tips) == 0 or not np.isfinite(tips).all():
            return IKResult(
                Status.INVALID_INPUT,
                np.zeros((0, 6)),
                None,
                f"tips must be (n, 3) finite, got {tips.shape}",
            )
        yaw_arr = np.broadcast_to(np.asarray(yaws, dtype=float), (len(tips),))
        q0 = self.q if q_start is None else np.asarray(q_start, dtype=float)
        return self._ik.solve(tips, yaw_arr, q0)

    # -- validation ---------------------------------------------------------------------------

    def check_context(
        self,
        *,
        held: str | None = None,
        pick_target: str | None = None,
        released: str | None = None,
        place_cell: Cell | None = None,
        lift_at_start: bool = True,
    ) -> CheckContext:
        """The checker's context for a movement from the world's current state.

        Args:
            held: The cube in the gripper (default: the world's held cube). A cube the world does
                not hold yet is taken as centred at the TCP and aligned with it.
            pick_target: The cube a pick movement ends at.
            released: The cube the open gripper still surrounds at the start (just placed).
            place_cell: The cell a place movement ends in.
            lift_at_start: For a held cube with no recorded grasp point: it may touch the table
                in the square where it is at the path's first waypoint.
        """
        held = self.held if held is None else held
        d = self.data
        held_in_base = None
        lift_xy = None
        if held is not None:
            if held not in self._cube_body:
                raise SimError(f"unknown cube {held!r}; cubes: {', '.join(self.cube_names)}")
            if held == self.held:
                b = self._cube_body[held]
                pos, xmat = d.xpos[b], d.xmat[b]
                grasp_xy = self.gripper.state.grasp_xy
                lift_xy = None if grasp_xy is None else grasp_xy.copy()
            else:
                pos, xmat = d.site_xpos[self._tcp], d.site_xmat[self._tcp]
            base_R = d.xmat[self._gripper_base].reshape(3, 3)
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, (base_R.T @ xmat.reshape(3, 3)).ravel())
            held_in_base = (base_R.T @ (pos - d.xpos[self._gripper_base]), quat)
        qpos = np.array(d.qpos)
        qpos.flags.writeable = False
        return CheckContext(
            qpos=qpos,
            held=held,
            held_in_base=held_in_base,
            lift_xy=lift_xy,
            lift_at_start=lift_at_start and held is not None,
            pick_target=pick_target,
            released=released,
            place_cell=place_cell,
        )

    def _path_input_error(self, qs: np.ndarray) -> ValidationResult | None:
        if qs.ndim != 2 or qs.shape[1] != 6 or len(qs) == 0 or not np.isfinite(qs).all():
            return ValidationResult(
                Status.INVALID_INPUT, message=f"qs must be (n, 6), got {qs.shape}"
            )
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        outside = ((qs < lo) | (qs > hi)).any(axis=1)
        if outside.any():
            i = int(np.argmax(outside))
            return ValidationResult(
                Status.INVALID_INPUT, i, None, f"waypoint {i} is outside the joint limits"
            )
        return None

    def validate(
        self,
        qs: np.ndarray,
        *,
        held: str | None = None,
        pick_target: str | None = None,
        place_cell: Cell | None = None,
        released: str | None = None,
    ) -> ValidationResult:
        """Check a joint trajectory for collisions before executing it
        (:meth:`dmptamp.sim.validation.Checker.validate`, the context from
        :meth:`check_context`).

        The arm, the gripper and the held cube are checked against the table and the cubes,
        with a margin, except the cube to be grasped at the end of a pick and the cube just
        released at the start of the next movement (each while the TCP is within 15 mm of its
        centre in XY), the table under the held cube where it is lifted and in the target
        cell at the end of a place, and a cube the held cube stands against where it is lifted
        (it may slide up along it, ``SLIDE``: docs/sim.md).

        Args:
            qs: Joint trajectory, shape (n, 6) [rad].
            held: The cube in the gripper (default: the world's held cube).
            pick_target: The cube a pick movement ends at.
            place_cell: The cell a place movement ends in.
            released: The cube the open gripper still surrounds at the start (just placed).

        Returns:
            :class:`~dmptamp.sim.results.ValidationResult`.
        """
        qs = np.asarray(qs, dtype=float)
        bad = self._path_input_error(qs)
        if bad is not None:
            return bad
        ctx = self.check_context(
            held=held, pick_target=pick_target, released=released, place_cell=place_cell
        )
        return self.checker.validate(qs, ctx)

    def clearances(
        self,
        qs: np.ndarray,
        *,
        held: str | None = None,
        pick_target: str | None = None,
        place_cell: Cell | None = None,
        released: str | None = None,
    ) -> np.ndarray:
        """The checker's clearance at every waypoint (:meth:`Checker.clearances`), shape (n,)
        [m]; same arguments as :meth:`validate`."""
        ctx = self.check_context(
            held=held, pick_target=pick_target, released=released, place_cell=place_cell
        )
        return self.checker.clearances(np.asarray(qs, dtype=float), ctx)

    def is_valid(
        self, q: np.ndarray, held: str | None = None, place_cell: Cell | None = None
    ) -> bool:
        """Single-configuration collision check (for sampling planners), within the margin.

        The held cube may touch the table where it was grasped, and in ``place_cell`` if given.
        The context is rebuilt only when the physics has moved or ``held`` or ``place_cell``
        changed, so repeated calls cost one kinematics and collision pass.

        Args:
            q: Arm joints, shape (6,) [rad].
            held: The cube carried in the gripper (default: the world's held cube).
            place_cell: A cell the held cube may rest in.
        """
        held = self.held if held is None else held
        key = (self._version, held, place_cell)
        if self._valid_ctx is None or self._valid_ctx[0] != key:
            ctx = self.check_context(held=held, place_cell=place_cell, lift_at_start=False)
            self._valid_ctx = (key, ctx)
        q = np.asarray(q, dtype=float)
        if ((q < self.joint_limits[:, 0]) | (q > self.joint_limits[:, 1])).any():
            return False
        return self.checker.is_valid(q, self._valid_ctx[1])

    # -- the gripper --------------------------------------------------------------------------

    @property
    def held(self) -> str | None:
        """The cube in the gripper, or None."""
        return self.gripper.held

    def grasp(self) -> GraspResult:
        """Close the gripper and detect the grasped cube by contacts on both pads."""
        return self.gripper.close(self._advance)

    def release(self) -> GraspResult:
        """Open the gripper and settle; report a cube that still sticks to the pads."""
        return self.gripper.open(self._advance)

    # -- state --------------------------------------------------------------------------------

    def move_cube(self, cube: str, xy: np.ndarray, yaw: float | None = None) -> None:
        """Put a cube standing on the table at ``xy`` [m] (yaw [rad], default unchanged), at
        rest; the physics state changes as if someone had moved it.

        Raises:
            SimError: For an unknown cube or the cube in the gripper.
        """
        if cube not in self._cube_qpos:
            raise SimError(f"unknown cube {cube!r}; cubes: {', '.join(self.cube_names)}")
        if cube == self.held:
            raise SimError(f"{cube} is in the gripper; release it first")
        d, adr, dof = self.data, self._cube_qpos[cube], self._cube_dof[cube]
        d.qpos[adr : adr + 2] = np.asarray(xy, dtype=float)[:2]
        d.qpos[adr + 2] = (
            self.table_height + float(self._cube_heights[self.cube_names.index(cube)]) / 2
        )
        if yaw is not None:
            d.qpos[adr + 3 : adr + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qvel[dof : dof + 6] = 0.0
        mujoco.mj_forward(self.model, d)
        self._version += 1

    def snapshot(self) -> Snapshot:
        """The full physics state and the grasp bookkeeping."""
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.zeros(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        return Snapshot(
            state=state,
            ctrl=np.array(d.ctrl),
            grasp=self.gripper.state,
            eq_active=np.array(d.eq_active),
            eq_data=np.array(m.eq_data),
        )

    def restore(self, snapshot: Snapshot) -> None:
        """Return to a :meth:`snapshot`."""
        m, d = self.model, self.data
        mujoco.mj_setState(m, d, snapshot.state, mujoco.mjtState.mjSTATE_INTEGRATION)
        d.ctrl[:] = snapshot.ctrl
        m.eq_data[:] = snapshot.eq_data
        d.eq_active[:] = snapshot.eq_active
        self.gripper.state = snapshot.grasp
        self._version += 1
        mujoco.mj_forward(m, d)

    # -- rendering ----------------------------------------------------------------------------

    def close(self) -> None:
        """Free the offscreen renderers (their GL contexts); the world stays usable."""
        self._offscreen.close()

    def render_array(
        self, camera: str = "overview", width: int = 640, height: int = 480
    ) -> np.ndarray:
        """Render the current state, shape (height, width, 3) uint8."""
        return self._offscreen.render(self.data, camera, width, height)

    def render(
        self, path_png: str | Path, camera: str = "overview", width: int = 640, height: int = 480
    ) -> Path:
        """Render the current state to a PNG file (written atomically)."""
        return write_png(Path(path_png), self.render_array(camera, width, height))

    @contextlib.contextmanager
    def record(
        self,
        path_mp4: str | Path | None,
        camera: str = "overview",
        fps: int = 30,
        width: int = 480,
        height: int = 360,
    ) -> Iterator[Recorder]:
        """Record the simulation inside the ``with`` block to an MP4 at ``fps`` of simulated time.

        With ``path_mp4=None`` the frames are only kept in the recorder (``rec.frames``,
        ``rec.times``).
        """
        rec = Recorder(camera, fps, width, height)
        self._recorder = rec
        try:
            yield rec
        finally:
            self._recorder = None
            if path_mp4 is not None and rec.frames:
                write_mp4(Path(path_mp4), rec.frames, fps)
            elif path_mp4 is not None:
                log.warning("no frames recorded for %s", path_mp4)


class _Gathered:
    """The arm's joints of a qpos whose arm entries are not contiguous (``copy()`` gathers)."""

    def __init__(self, qpos: np.ndarray, index: np.ndarray) -> None:
        self._qpos, self._index = qpos, index

    def copy(self) -> np.ndarray:
        return np.array(self._qpos[self._index])
