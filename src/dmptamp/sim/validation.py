"""Collision checking of joint trajectories before they run: a sound swept check in MuJoCo.

:class:`Checker` owns a copy of the compiled scene used only for collision queries (the robot's
collision meshes replaced by their bounding boxes, :func:`dmptamp.sim.scene.checker_model`). It
checks every robot geom and the held cube against the table and the cubes, with a margin m. A
check is described by a frozen :class:`CheckContext`: where the cubes are (the physics state),
which cube is held and where it sits in the gripper, and the contacts the movement makes on
purpose (the pick target, the cube just released, the lift square and the place cell).

Soundness: two parts of the robot are tracked apart, the flange-rigid geoms (last wrist link,
gripper, held cube) and the other arm links. :func:`~dmptamp.sim.sweep.path_sweep_bounds`
bounds how far any point of each part moves along the path (linear in joint space between
waypoints). Where a configuration has clearance c for a part (its exact distance to the table
and the cubes up to the look-ahead, or its height above the environment), the next check is at
most max(c − m, 2m) of that part's bound further: conservative advancement after Schwarzer, Saha
and Latombe, "Adaptive dynamic collision checking for single and multiple articulated robots in
complex environments", IEEE T-RO 21(3), 2005. With c − m nothing comes closer than m; with 2m
both checks have clearance ≥ m and every configuration between is within m of motion of one of
them. A step 1.5 times as long is kept where the far end's clearance covers the rest. Near an
allowed contact the step is capped by the distance to the edge of its zone; while grasping or
setting down a cube the gripper's margin to the table is :data:`TOUCH` (steps of 2 TOUCH near
it); a held cube within the margin of a cube at the first waypoint, in its lift square, may
slide along that cube while in the square, its margin to it -``SLIDE`` (steps of 2 SLIDE near
it: never more than 2 SLIDE deep). The loops run compiled (``_check_kernels``, ``_check_paths``,
``_check_context``): the robot is posed by its own DH forward kinematics (each checked geom
keeps its pose in its link's frame; the cubes stand still during a check, so the scene's
kinematics runs once per context), and a robot geom and a cube are measured exactly
(``mj_geomDistance``) only when the distance of the geom's bounding sphere to the cube's box, a
lower bound, is below the look-ahead.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmptamp.errors import SimError
from dmptamp.sim import _check_context as ctx_kernels
from dmptamp.sim import _check_kernels as kernels
from dmptamp.sim import scene
from dmptamp.sim._check_kernels import ARM_LOOKAHEAD, LOOKAHEAD, PICK_ZONE, SLIDE, TOUCH
from dmptamp.sim.config import Cell
from dmptamp.sim.kinematics import dh_frames
from dmptamp.sim.results import Status, ValidationResult

__all__ = [
    "ARM_LOOKAHEAD",
    "LOOKAHEAD",
    "PICK_ZONE",
    "SLIDE",
    "SWEEP_EXTENT",
    "TOUCH",
    "CheckContext",
    "Checker",
    "ConfigCheck",
]

# One extent for every link, as the whole-robot sweep bound took it before the checker measured
# each link's (Checker.link_extents): it covers the gripper and a held cube but not the upper
# arm's and forearm's capsules, up to 0.22 m from the DH chain (tests/sim/test_checker.py).
SWEEP_EXTENT = 0.09


@dataclass(frozen=True, eq=False)
class CheckContext:
    """Everything a check needs besides the joint path.

    Attributes:
        qpos: The physics state's qpos (cube poses, finger joints); the arm's joints are set per
            checked configuration. Read-only.
        held: The cube in the gripper, or None.
        held_in_base: The held cube's pose in the gripper's base frame as (position (3,) [m],
            quaternion (4,)), or None for none held.
        lift_xy: Where the held cube was lifted from, XY (2,) [m]: it may touch the table in that
            square; None for none, unless ``lift_at_start``.
        lift_at_start: The held cube's lift square is where it is at the path's first waypoint
            (a cube about to be lifted that the world does not hold yet).
        pick_target: The cube a pick movement ends at (contacts with it allowed near the TCP).
        released: The cube just released (contacts allowed while the TCP is near it).
        place_cell: The cell a place movement ends in (the held cube may touch the table there).
    """

    qpos: np.ndarray
    held: str | None = None
    held_in_base: tuple[np.ndarray, np.ndarray] | None = None
    lift_xy: np.ndarray | None = None
    lift_at_start: bool = False
    pick_target: str | None = None
    released: str | None = None
    place_cell: Cell | None = None


@dataclass(frozen=True)
class ConfigCheck:
    """One checked configuration.

    Attributes:
        hit: The first robot/environment geom pair closer than the margin, or None.
        flange: Lower bound on the flange-rigid geoms' distance to the environment [m], exact
            up to :data:`LOOKAHEAD`, capped at the edge of an allowed-contact zone plus the margin.
        arm: The same for the other arm links, exact up to :data:`ARM_LOOKAHEAD` [m].
        floor: The smallest step the flange part may take [m].
    """

    hit: tuple[int, int] | None
    flange: float
    arm: float
    floor: float


class Checker:
    """Collision queries on a checker copy of a compiled scene.

    The checked robot geoms are posed by the arm's own forward kinematics
    (:func:`~dmptamp.sim.kinematics.dh_frames`): each keeps one pose in the DH frame of its link
    (the gripper's with the fingers as the context's physics state has them), so a checked
    configuration costs the six DH transforms, not the whole scene's kinematics.

    Args:
        model: The physics model the checker mirrors (same geoms and ids).
        checker_model: Its checker copy (:func:`dmptamp.sim.scene.checker_model`).
        cube_names: The cubes, in the scene's order.
        cells: The grid's cells and their centres, shape (m, 2) [m].
        cell_centres: The cells' XY centres, shape (m, 2) [m].
        zone_side: Side of the held cube's lift and target squares [m] (the success square).
        margin: The margin m [m].
        flange2tcp: The TCP in the flange frame, shape (4, 4).
        base2world: The arm's base frame in the world, shape (4, 4).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        checker_model: mujoco.MjModel,
        cube_names: tuple[str, ...],
        cells: tuple[Cell, ...],
        cell_centres: np.ndarray,
        zone_side: float,
        margin: float,
        flange2tcp: np.ndarray,
        base2world: np.ndarray | None = None,
    ) -> None:
        m = checker_model
        if m.ngeom != model.ngeom:
            raise SimError("checker model differs from the physics model in its geoms")
        self.model = m
        self.data = d = mujoco.MjData(m)
        self.cube_names = cube_names
        self._cube_index = {n: i for i, n in enumerate(cube_names)}
        self._cube_body = {n: m.body(n).id for n in cube_names}
        self._cube_geom = np.array([m.geom(n).id for n in cube_names], dtype=np.int64)
        self._cell_centre = dict(zip(cells, np.asarray(cell_centres, float), strict=True))
        self._margin = float(margin)
        self._flange2tcp = np.asarray(flange2tcp, float)
        base = np.eye(4) if base2world is None else np.asarray(base2world, float)
        self._zone_half = zone_side / 2 + 0.005
        self._table = m.geom(scene.TABLE).id
        self._proxy = m.geom(scene.HELD_PROXY).id
        self._gripper_base = m.body(scene.GRIPPER_BASE).id
        m.geom_sameframe[self._proxy] = 0  # its pose in the body is set per context
        qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in scene.ARM_JOINTS], dtype=np.int64)
        self.qadr = qadr
        robot_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith(scene.ARM_PREFIX)}
        collidable = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        robot = np.array(
            [bool(collidable[g]) and int(m.geom_bodyid[g]) in robot_bodies for g in range(m.ngeom)]
        )
        # The base and the shoulder only turn about the vertical axis at the mount: never checked.
        for name in (scene.ARM_PREFIX + "base", scene.ARM_PREFIX + "shoulder_link"):
            robot &= m.geom_bodyid != m.body(name).id
        self._robot = robot
        # the DH frame each body is rigid with: link k after joint k (frame 6 is the flange)
        links = ("upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")
        link_body = {m.body(scene.ARM_PREFIX + name).id: k for k, name in enumerate(links, 2)}
        body_link = np.full(m.nbody, -1, dtype=np.int64)
        for b in range(m.nbody):
            k = b
            while k > 0 and k not in link_body:
                k = int(m.body_parentid[k])
            body_link[b] = link_body.get(k, -1)
        self.flange_geom = body_link[m.geom_bodyid] == 6
        d.qpos[:] = 0.0
        mujoco.mj_kinematics(m, d)
        table_R = d.geom_xmat[self._table].reshape(3, 3)
        if m.geom_type[self._table] != mujoco.mjtGeom.mjGEOM_BOX or not np.allclose(
            table_R, np.eye(3)
        ):
            raise SimError("the checker needs an axis-aligned box table")
        self.table_top = float(d.geom_xpos[self._table, 2] + m.geom_size[self._table, 2])
        # the kernels' set-up, reached by address (kept alive here)
        n_f, n_i, n_s = kernels.workspace_sizes(len(cube_names))
        self._ws_f = np.zeros(n_f)
        self._ws_i = np.zeros(n_i, dtype=np.int64)
        self._scratch = np.zeros(n_s)
        self._tpl_i = np.zeros((2, 3, kernels.MAX_ROWS), dtype=np.int64)
        self._tpl_f = np.zeros((2, kernels.MAX_ROWS, kernels.ROW_F))
        self._tpl_n = np.zeros(2, dtype=np.int64)
        frames = np.zeros((7, 12))
        base12 = np.r_[base[:3, :3].ravel(), base[:3, 3]]
        dh_frames(d.qpos[qadr].copy(), base12, frames)
        for holding in (0, 1):
            active = robot.copy()
            active[self._proxy] = bool(holding)
            ids = np.flatnonzero(active)
            if len(ids) > kernels.MAX_ROWS:
                raise SimError(
                    f"the checker handles {kernels.MAX_ROWS} robot geoms, got {len(ids)}"
                )
            self._tpl_n[holding] = len(ids)
            for r, g in enumerate(ids.tolist()):
                k = int(body_link[m.geom_bodyid[g]])
                self._tpl_i[holding, :, r] = (g, k, int(k == 6))
                self._tpl_f[holding, r] = self._row(m, d, g, frames[k])
        self.link_extents = self._link_extents(m, d, body_link, robot, frames)
        self._cube_bodies = np.array([m.body(n).id for n in cube_names], dtype=np.int64)
        consts = np.zeros(ctx_kernels.N_CONSTS)
        consts[ctx_kernels.C_TABLE_TOP] = self.table_top
        consts[ctx_kernels.C_MARGIN] = self._margin
        consts[ctx_kernels.C_ZONE_HALF] = self._zone_half
        consts[ctx_kernels.C_BASE : ctx_kernels.C_BASE + 12] = base12
        consts[ctx_kernels.C_TCP : ctx_kernels.C_TCP + 3] = self._flange2tcp[:3, 3]
        self._consts = consts
        self._ints = np.zeros(ctx_kernels.N_INTS, dtype=np.int64)
        self._ints[[ctx_kernels.S_PROXY, ctx_kernels.S_TABLE, ctx_kernels.S_GRIPPER_BASE]] = (
            self._proxy, self._table, self._gripper_base,
        )  # fmt: skip
        self._views = [d.qpos, d.xpos, d.geom_xpos, d.geom_xmat, m.geom_pos, m.geom_quat,
                       m.geom_size, m.geom_rbound, m.geom_aabb]  # fmt: skip
        for v in self._views:
            if not (v.flags.c_contiguous and v.dtype == np.float64):
                raise SimError("MuJoCo's arrays are expected as contiguous float64 views")
        tab = np.zeros(kernels.N_TABLE, dtype=np.int64)
        tab[kernels.T_M], tab[kernels.T_D] = m._address, d._address
        tab[kernels.T_WS_F], tab[kernels.T_NWS_F] = self._ws_f.ctypes.data, n_f
        tab[kernels.T_WS_I], tab[kernels.T_NWS_I] = self._ws_i.ctypes.data, n_i
        tab[kernels.T_XPOS], tab[kernels.T_XMAT] = d.geom_xpos.ctypes.data, d.geom_xmat.ctypes.data
        tab[kernels.T_NGEOM] = m.ngeom
        tab[kernels.T_SCRATCH], tab[kernels.T_NSCRATCH] = self._scratch.ctypes.data, n_s
        tab[ctx_kernels.T_TPL_I] = self._tpl_i.ctypes.data
        tab[ctx_kernels.T_TPL_F] = self._tpl_f.ctypes.data
        tab[ctx_kernels.T_TPL_N] = self._tpl_n.ctypes.data
        tab[ctx_kernels.T_CUBE_GEOM] = self._cube_geom.ctypes.data
        tab[ctx_kernels.T_CUBE_BODY] = self._cube_bodies.ctypes.data
        tab[ctx_kernels.T_QADR] = self.qadr.ctypes.data
        tab[ctx_kernels.T_C_QPOS], tab[ctx_kernels.T_C_XPOS] = (
            d.qpos.ctypes.data,
            d.xpos.ctypes.data,
        )
        tab[ctx_kernels.T_M_POS], tab[ctx_kernels.T_M_QUAT] = (
            m.geom_pos.ctypes.data,
            m.geom_quat.ctypes.data,
        )
        tab[ctx_kernels.T_M_SIZE] = m.geom_size.ctypes.data
        tab[ctx_kernels.T_M_RBOUND] = m.geom_rbound.ctypes.data
        tab[ctx_kernels.T_M_AABB] = m.geom_aabb.ctypes.data
        tab[ctx_kernels.T_CONSTS], tab[ctx_kernels.T_INTS] = (
            consts.ctypes.data,
            self._ints.ctypes.data,
        )
        tab[ctx_kernels.T_NBODY], tab[ctx_kernels.T_NQ] = m.nbody, m.nq
        tab[ctx_kernels.T_NCUBES] = len(cube_names)
        self.table_addresses = tab
        self._req = np.zeros(ctx_kernels.N_REQUEST, dtype=np.int64)
        self._req_f = np.zeros(ctx_kernels.N_REQUEST_F)
        self._applied: CheckContext | None = None
        self._last_q = np.asarray(d.qpos[qadr], dtype=float).copy()

    def _link_extents(
        self,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        body_link: np.ndarray,
        robot: np.ndarray,
        frames: np.ndarray,
    ) -> np.ndarray:
        """How far the checked geoms of links 2..6 reach from their DH segments (origin k - 1
        to k; link 6: origin 5 to 6 to the TCP), the whole-robot sweep bound's extents [m],
        shape (5,). Measured on the checker model at the joints' zeros (a link is rigid with its
        segment) over the fingers' whole range and the proxy's compiled size (larger than any
        held cube): a box by its corners, a capsule or cylinder by its end spheres, the largest
        distance to the nearest segment point. ``frames`` are the DH frames at that pose."""
        origins = [frames[k, 9:] for k in range(7)]
        tcp = frames[6, 9:] + frames[6, :9].reshape(3, 3) @ self._flange2tcp[:3, 3]
        segments = {k: [(origins[k - 1], origins[k])] for k in range(2, 6)}
        segments[6] = [(origins[5], origins[6]), (origins[6], tcp)]
        fingers = [j for j in range(m.njnt) if m.jnt_bodyid[j] in np.flatnonzero(body_link == 6)]
        qadr = self.qadr
        out = np.zeros(5)
        for which in (0, 1):  # the fingers at either end of their range
            d.qpos[:] = 0.0
            for j in fingers:
                d.qpos[m.jnt_qposadr[j]] = m.jnt_range[j, which] if m.jnt_limited[j] else 0.0
            mujoco.mj_kinematics(m, d)
            for g in np.flatnonzero(robot | (np.arange(m.ngeom) == self._proxy)).tolist():
                k = int(body_link[m.geom_bodyid[g]])
                pts = _extreme_points(m, d, g)
                # per point: its distance to the nearest segment, plus its radius
                near = np.min([_segment_distance(pts[:, :3], a, b) for a, b in segments[k]], 0)
                out[k - 2] = max(out[k - 2], float(np.max(near + pts[:, 3])))
        d.qpos[:] = 0.0
        d.qpos[qadr] = 0.0
        mujoco.mj_kinematics(m, d)
        return out

    @staticmethod
    def _row(m: mujoco.MjModel, d: mujoco.MjData, g: int, frame: np.ndarray) -> np.ndarray:
        """A geom's kernel row: its pose in ``frame`` (12,) and its shape's extents."""
        t = int(m.geom_type[g])
        size = m.geom_size[g]
        row = np.zeros(kernels.ROW_F)
        R = frame[:9].reshape(3, 3)
        row[:9] = (R.T @ d.geom_xmat[g].reshape(3, 3)).ravel()
        row[9:12] = R.T @ (d.geom_xpos[g] - frame[9:])
        geom = mujoco.mjtGeom
        if t == int(geom.mjGEOM_BOX):
            row[12:15] = size
        elif t in (int(geom.mjGEOM_CAPSULE), int(geom.mjGEOM_CYLINDER)):
            # a cylinder counts as its capsule (at most r too low: conservative)
            row[14], row[15] = size[1], size[0]
        elif t == int(geom.mjGEOM_SPHERE):
            row[15] = size[0]
        else:
            name = mujoco.mjtGeom(t).name
            raise SimError(f"the checker handles boxes, capsules, cylinders, spheres; got {name}")
        row[16] = m.geom_rbound[g]
        return row

    # -- set-up -------------------------------------------------------------------------------

    def _prepare(self, ctx: CheckContext, q: np.ndarray | None) -> None:
        """Apply ``ctx`` (the arm at ``q`` if given, else as in ``ctx.qpos``) to the kernels'
        workspace and the checker's model (the held-cube proxy). The checker's MuJoCo structs
        are a workspace: whatever a previous context left there is overwritten."""
        for name in (ctx.held, ctx.pick_target, ctx.released):
            if name is not None and name not in self._cube_body:
                raise SimError(f"unknown cube {name!r}; cubes: {', '.join(self.cube_names)}")
        if ctx.place_cell is not None and ctx.place_cell not in self._cell_centre:
            raise SimError(f"unknown cell {ctx.place_cell}; cells: {list(self._cell_centre)}")
        req, req_f = self._req, self._req_f
        index = self._cube_index
        req[ctx_kernels.Q_HELD] = -1 if ctx.held is None else index[ctx.held]
        req[ctx_kernels.Q_PICK] = -1 if ctx.pick_target is None else index[ctx.pick_target]
        req[ctx_kernels.Q_RELEASED] = -1 if ctx.released is None else index[ctx.released]
        req[ctx_kernels.Q_LIFT] = ctx.lift_xy is not None
        req[ctx_kernels.Q_LIFT_AT_START] = ctx.lift_at_start
        if ctx.lift_xy is not None:
            req_f[ctx_kernels.R_LIFT : ctx_kernels.R_LIFT + 2] = ctx.lift_xy[:2]
        cell = None if ctx.place_cell is None else self._cell_centre[ctx.place_cell]
        req[ctx_kernels.Q_CELL] = cell is not None
        if cell is not None:
            req_f[ctx_kernels.R_CELL : ctx_kernels.R_CELL + 2] = cell
        if ctx.held is not None:
            if ctx.held_in_base is None:
                raise SimError(f"the context holds {ctx.held} but gives no pose for it")
            pos, quat = ctx.held_in_base
            req_f[ctx_kernels.R_HELD_POS : ctx_kernels.R_HELD_POS + 3] = pos
            req_f[ctx_kernels.R_HELD_QUAT : ctx_kernels.R_HELD_QUAT + 4] = quat
        q0 = ctx.qpos[self.qadr] if q is None else np.asarray(q, dtype=float)
        ctx_kernels.prepare_entry(
            self.table_addresses, req, req_f, np.ascontiguousarray(ctx.qpos, dtype=float),
            np.ascontiguousarray(q0, dtype=float),
        )  # fmt: skip
        self._applied = ctx

    def _ready(self, ctx: CheckContext, q: np.ndarray | None = None) -> None:
        """Apply ``ctx`` unless it is the one applied last (then as it was applied)."""
        if self._applied is not ctx:
            self._prepare(ctx, q)

    def forget(self) -> None:
        """Forget the applied context (a caller that wrote the workspace itself calls this)."""
        self._applied = None

    @property
    def zone_half(self) -> float:
        """Half side of the held cube's lift and target squares [m]."""
        return self._zone_half

    @property
    def extent(self) -> tuple[float, float]:
        """(ρ, e) of the flange-rigid geoms in the applied context [m]: their reach from the
        flange axis through the TCP and from the TCP."""
        return float(self._ws_f[kernels.F_RHO]), float(self._ws_f[kernels.F_EXT])

    def slides_along(self, ctx: CheckContext) -> tuple[str, ...]:
        """The cubes the held cube, and the gripper holding it, may slide along in ``ctx`` (the
        cubes within the margin of either at its configuration, the held cube in its lift
        square: module docstring), by name; () without a held cube."""
        self._prepare(ctx, None)
        bits = int(self._ws_i[kernels.I_SLIDE]) | int(self._ws_i[kernels.I_SLIDE_GRIP])
        others = [n for n in self.cube_names if n != ctx.held]
        return tuple(n for c, n in enumerate(others) if (bits >> c) & 1)

    # -- queries ------------------------------------------------------------------------------

    def validate(self, qs: np.ndarray, ctx: CheckContext) -> ValidationResult:
        """Check a joint trajectory (module docstring).

        Args:
            qs: Joint trajectory, shape (n, 6) [rad], inside the joint limits (the world checks).
            ctx: The context.

        Returns:
            :class:`ValidationResult` with the first colliding waypoint and the body pair.
        """
        qs = np.ascontiguousarray(qs, dtype=float)
        # the context at the first waypoint: the cubes' top, the flange bodies' extent and, for
        # a cube not yet in the gripper, the square it is lifted from
        self._prepare(ctx, qs[0])
        h1, h2, i, n_checked = ctx_kernels.validate_qs_entry(
            self.table_addresses, qs, self.link_extents
        )
        self._last_q = qs[-1] if h1 < 0 else qs[min(int(i), len(qs) - 1)]
        return self.result(int(h1), int(h2), int(i), int(n_checked), ctx)

    def result(
        self, h1: int, h2: int, i: int, n_checked: int, ctx: CheckContext | None
    ) -> ValidationResult:
        """The :class:`ValidationResult` of a kernel's ``(hit1, hit2, waypoint, n_checked)``."""
        if h1 < 0:
            return ValidationResult(Status.SUCCESS, n_checked=n_checked)
        pair = (self.label(h1, ctx), self.label(h2, ctx))
        msg = f"{pair[0]} hits {pair[1]} at waypoint {i}"
        return ValidationResult(Status.COLLISION, i, pair, msg, n_checked)

    def is_valid(self, q: np.ndarray, ctx: CheckContext) -> bool:
        """Whether one configuration keeps the margin (for sampling planners): only the pairs
        that may lie inside it are measured."""
        self._ready(ctx)
        q = np.ascontiguousarray(q, dtype=float)
        self._last_q = q
        return bool(ctx_kernels.valid_entry(self.table_addresses, q))

    def check(self, q: np.ndarray, ctx: CheckContext) -> ConfigCheck:
        """One configuration's hit and clearances, as the advancement uses them."""
        self._ready(ctx)
        q = np.ascontiguousarray(q, dtype=float)
        self._last_q = q
        h1, h2, c_f, c_a, floor = ctx_kernels.check_entry(self.table_addresses, q, False)
        return ConfigCheck(None if h1 < 0 else (int(h1), int(h2)), c_f, c_a, floor)

    def clearances(self, qs: np.ndarray, ctx: CheckContext) -> np.ndarray:
        """The smallest distance of the robot and the held cube to the table and the other cubes
        at every waypoint, capped at :data:`LOOKAHEAD` (exact below it), leaving out the contacts
        a grasp or a set-down makes on purpose; shape (n,) [m]."""
        qs = np.ascontiguousarray(qs, dtype=float)
        self._ready(ctx, qs[0])
        self._last_q = qs[-1]
        return np.asarray(ctx_kernels.clearance_entry(self.table_addresses, qs))

    def grasp_zone_left(self, ctx: CheckContext) -> float:
        """How far the gripper is, at the configuration checked last, inside a zone where it
        grasps or sets down a cube, or <= 0 outside every one [m]."""
        self._ready(ctx)
        return float(ctx_kernels.zone_entry(self.table_addresses, self._last_q))

    def posed(self, q: np.ndarray, ctx: CheckContext) -> mujoco.MjData:
        """A fresh ``MjData`` of the checker model at ``q`` in ``ctx`` by MuJoCo's own
        kinematics (the held-cube proxy as the context sets it): the reference an audit measures
        the checker against."""
        self._ready(ctx)
        d = mujoco.MjData(self.model)
        d.qpos[:] = ctx.qpos
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        return d

    def robot_poses(self, q: np.ndarray, ctx: CheckContext) -> tuple[np.ndarray, np.ndarray]:
        """The checked robot geoms' world poses at ``q`` in ``ctx`` as the kernels compute them
        (their own kinematics): ids (n,) and poses (n, 12): position, rotation row-major."""
        self._ready(ctx)
        q = np.ascontiguousarray(q, dtype=float)
        self._last_q = q
        poses = ctx_kernels.poses_entry(self.table_addresses, q)
        return self.active_geoms(ctx.held is not None)[0], poses

    def active_geoms(self, holding: bool) -> tuple[np.ndarray, np.ndarray]:
        """The checked robot geom ids and whether each is rigid with the flange."""
        n = int(self._tpl_n[int(holding)])
        ids = self._tpl_i[int(holding), 0, :n].copy()
        return ids, self._tpl_i[int(holding), 2, :n].astype(bool)

    @property
    def table(self) -> int:
        """The table's geom id."""
        return self._table

    def label(self, geom: int, ctx: CheckContext | None = None) -> str:
        """A geom's name for messages: its body, the geom for the world body, the held cube."""
        if geom == self._proxy:
            return f"held:{ctx.held if ctx is not None else '?'}"
        m = self.model
        body = int(m.geom_bodyid[geom])
        return m.body(body).name if body else m.geom(geom).name


def _extreme_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray:
    """Points whose spheres cover a geom (its farthest point from any segment is among them):
    a box's corners (radius 0), a capsule's or cylinder's end-sphere centres and a sphere's
    centre (their radius), shape (k, 4): world position, radius."""
    t = int(m.geom_type[g])
    size = m.geom_size[g]
    R = d.geom_xmat[g].reshape(3, 3)
    geom = mujoco.mjtGeom
    if t == int(geom.mjGEOM_BOX):
        local = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * size
        radius = np.zeros(8)
    elif t in (int(geom.mjGEOM_CAPSULE), int(geom.mjGEOM_CYLINDER)):
        local = np.array([[0.0, 0.0, -size[1]], [0.0, 0.0, size[1]]])
        radius = np.full(2, size[0])
    elif t == int(geom.mjGEOM_SPHERE):
        local, radius = np.zeros((1, 3)), np.full(1, size[0])
    else:
        raise SimError(f"the checker handles boxes, capsules, cylinders, spheres; got {t}")
    return np.column_stack([d.geom_xpos[g] + local @ R.T, radius])


def _segment_distance(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 3) to the segment from ``a`` to ``b`` [m]."""
    ab = b - a
    u = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
    dist: np.ndarray = np.linalg.norm(pts - (a + u[:, None] * ab), axis=1)
    return dist
