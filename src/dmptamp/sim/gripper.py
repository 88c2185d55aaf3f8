"""The Robotiq 2F-85: closing on a cube, opening, and the grasp it holds.

The grasp is physical (friction between the pads, design.md §10.6 done better): a cube is held
when both pads touch it after closing. The bookkeeping here is the cube held, its pose relative
to the TCP at the grasp (to detect slip) and where it was lifted from. An optional ``attach``
mode (``SimSettings.grasp_mode``) welds the cube to the gripper, as the thesis tied it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from dmptamp.sim import scene
from dmptamp.sim.config import SimSettings
from dmptamp.sim.execution import ContactRoles, pad_contacts
from dmptamp.sim.results import GraspResult, Status

GRIPPER_CLOSED_CTRL = 255.0  # 2f85.xml: ctrlrange 0..255
#: How far above the table the closed pads stay at a grasp [m]: a standard cube (0.04 m) grasped
#: at its centre leaves them 3.9 mm above it; every cube is grasped with at least this much.
PAD_CLEARANCE = 0.004
_PROBE_HEIGHT = 0.06  # the probe cube is taller than the pads reach: they close on its side


@functools.lru_cache(maxsize=4)
def _probe_model(settings: SimSettings) -> mujoco.MjModel:
    """The 2F-85 alone, fixed in space, with a floating probe cube between its fingers and no
    gravity: closing on the probe puts the pads where they are when they hold a cube."""
    spec = mujoco.MjSpec.from_file(str(scene.robotiq_2f85_xml()))
    scene.set_options(spec, settings)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    pinch = spec.site("pinch")
    # the pinch site in the world: base_mount (z 0.007) and base (z 0.0038) turn about z only
    at = np.asarray(pinch.pos) + np.array([0.0, 0.0, 0.0038 + 0.007])
    probe = spec.worldbody.add_body(name="probe", pos=at.tolist())
    probe.add_freejoint(name="probe_free")
    probe.add_geom(
        name="probe",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.02, 0.02, _PROBE_HEIGHT / 2],
        density=settings.cube_density,
        friction=[settings.cube_friction, 0.005, 0.0001],
        condim=4,
        solref=list(scene.HARD_SOLREF),
        solimp=list(scene.HARD_SOLIMP),
    )
    return spec.compile()


@functools.lru_cache(maxsize=256)
def closed_pad_drop(side: float, settings: SimSettings) -> float:
    """How far the 2F-85's pads reach beyond the TCP, along the gripper's approach axis, when
    closed on a cube of side ``side`` [m]: the fingers are a four-bar linkage whose pads move on
    an arc, lower the further they close (about 15 mm for a 0.048 m cube, 17.6 mm for 0.024 m).

    Measured, not tabulated: the gripper alone (its own MJCF, this project's contact settings)
    closes on a floating probe of that side for ``close_time`` + ``settle_time``. A real grasp
    on the table reaches the same within 0.2 mm for light cubes and less far for heavy, tall ones
    (the load deflects the linkage), never more than 0.5 mm further (``tests/sim/test_gripper.py``).
    """
    m = _probe_model(settings)
    d = mujoco.MjData(m)
    probe = m.geom("probe").id
    half = np.array([side / 2, side / 2, _PROBE_HEIGHT / 2])
    m.geom_size[probe] = half
    m.geom_rbound[probe] = float(np.linalg.norm(half))
    m.geom_aabb[probe] = np.concatenate([np.zeros(3), half])
    mujoco.mj_forward(m, d)
    d.ctrl[m.actuator("fingers_actuator").id] = GRIPPER_CLOSED_CTRL
    mujoco.mj_step(
        m, d, nstep=round((settings.close_time + settings.settle_time) / settings.timestep)
    )
    return _pad_reach(m, d)


@functools.lru_cache(maxsize=4)
def open_pad_reach(settings: SimSettings) -> float:
    """How far the open 2F-85's pads reach beyond the TCP along the approach axis [m]
    (measured like :func:`closed_pad_drop`, the fingers left open): what must clear an obstacle's
    top when the open gripper passes over it."""
    m = _probe_model(settings)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return _pad_reach(m, d)


def _pad_reach(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """The furthest point of the four pads beyond the pinch site, along its approach axis [m]."""
    tcp = d.site_xpos[m.site("pinch").id]
    axis = d.site_xmat[m.site("pinch").id].reshape(3, 3)[:, 2]  # the approach direction
    reach = -np.inf
    for name in ("left_pad1", "left_pad2", "right_pad1", "right_pad2"):
        g = m.geom(name).id
        R = d.geom_xmat[g].reshape(3, 3)
        reach = max(
            reach, float((d.geom_xpos[g] - tcp) @ axis + np.abs(R.T @ axis) @ m.geom_size[g])
        )
    return reach


def grasp_height(side: float, height: float, settings: SimSettings) -> float:
    """The TCP's height above the table for a top-down grasp of a cube [m]: its centre
    (design.md §2, h_grasp = Ĥ/2), raised where the closed pads would otherwise come nearer the
    table than :data:`PAD_CLEARANCE` (short, narrow cubes: the pads reach further the further
    they close, :func:`closed_pad_drop`), and never above the cube's top."""
    raised = closed_pad_drop(round(side, 5), settings) + PAD_CLEARANCE
    return float(min(max(height / 2, raised), height))


def rigid_inv(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, shape (4, 4)."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _pose(xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = xmat.reshape(3, 3)
    T[:3, 3] = xpos
    return T


@dataclass(frozen=True)
class GraspState:
    """The grasp bookkeeping (part of a world snapshot).

    Attributes:
        held: The cube held, or None.
        held_rel: Its pose in the TCP frame at the grasp, shape (4, 4), or None.
        grasp_xy: Where it was lifted from, XY (2,) [m], or None.
    """

    held: str | None = None
    held_rel: np.ndarray | None = None
    grasp_xy: np.ndarray | None = None


class Gripper:
    """Closes, opens and keeps the grasp of the world's gripper.

    Args:
        model: The physics model.
        data: Its data.
        roles: Whose geoms are whose (the pads, the cubes).
        settings: Close, open and settle times; the grasp mode.

    Closing and opening step the physics through the ``advance`` they are given (the world's
    stepping, with its recorder), not one kept here: a bound method of the world kept by its own
    gripper would be a reference cycle, and a world in a cycle (its models, about 90 MB) is freed
    only when the cyclic garbage collector happens to run, not when its last reference goes.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        roles: ContactRoles,
        settings: SimSettings,
    ) -> None:
        self._model, self._data, self._roles = model, data, roles
        self._settings = settings
        self._tcp = model.site(scene.TCP_SITE).id
        self._base = model.body(scene.GRIPPER_BASE).id
        self._actuator = model.actuator(scene.GRIPPER_ACTUATOR).id
        self._arm_act = np.array([model.actuator(a).id for a in scene.ARM_ACTUATORS])
        self._arm_qpos = np.array([model.jnt_qposadr[model.joint(j).id] for j in scene.ARM_JOINTS])
        names = set(roles.cube_of_geom.values())
        self._body = {n: model.body(n).id for n in names}
        self._weld = {n: model.equality(f"attach_{n}").id for n in names}
        self.state = GraspState()

    @property
    def held(self) -> str | None:
        """The cube held, or None."""
        return self.state.held

    def cube_in_tcp(self, cube: str) -> np.ndarray:
        """A cube's pose in the TCP frame now, shape (4, 4)."""
        d, b = self._data, self._body[cube]
        tcp = _pose(d.site_xpos[self._tcp], d.site_xmat[self._tcp])
        return rigid_inv(tcp) @ _pose(d.xpos[b], d.xmat[b])

    def slip(self) -> float:
        """How far the held cube has moved relative to the TCP since the grasp [m]."""
        s = self.state
        if s.held is None or s.held_rel is None:
            return 0.0
        return float(np.linalg.norm(self.cube_in_tcp(s.held)[:3, 3] - s.held_rel[:3, 3]))

    def pads_touch(self, cube: str) -> bool:
        """Whether both pads touch ``cube``."""
        d = self._data
        left, right = pad_contacts(d.contact.geom[: d.ncon], self._roles)
        return cube in left and cube in right

    def forget(self) -> None:
        """Nothing is held any more (a drop or an opening)."""
        self.state = GraspState()

    def _hold_arm(self) -> None:
        self._data.ctrl[self._arm_act] = self._data.qpos[self._arm_qpos]

    def close(self, advance: Callable[[int], object]) -> GraspResult:
        """Close the gripper, stepping the physics with ``advance(n_steps)``, and detect the
        grasped cube by contacts on both pads."""
        st, d = self._settings, self._data
        d.ctrl[self._actuator] = GRIPPER_CLOSED_CTRL
        self._hold_arm()
        advance(round(st.close_time / st.timestep))
        left, right = pad_contacts(d.contact.geom[: d.ncon], self._roles)
        both = sorted(left & right)
        if len(both) != 1:
            what = "no cube" if not both else "several cubes: " + ", ".join(both)
            return GraspResult(Status.GRASP_FAILED, None, f"both pads touch {what}")
        cube = both[0]
        self.state = GraspState(
            cube, self.cube_in_tcp(cube), np.array(d.xpos[self._body[cube]][:2])
        )
        if st.grasp_mode == "attach":
            self._weld_on(cube)
        return GraspResult(Status.SUCCESS, cube)

    def _weld_on(self, cube: str) -> None:
        m, d = self._model, self._data
        eq = self._weld[cube]
        b = self._body[cube]
        # the cube in the gripper base frame
        rel = rigid_inv(_pose(d.xpos[self._base], d.xmat[self._base])) @ _pose(d.xpos[b], d.xmat[b])
        # weld eq_data: anchor (3), relpos (3), relquat (4), torquescale (1); body2 in body1
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel[:3, 3]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rel[:3, :3].flatten())
        m.eq_data[eq, 6:10] = quat
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1

    def open(self, advance: Callable[[int], object]) -> GraspResult:
        """Open the gripper and settle, stepping the physics with ``advance(n_steps)``; report a
        cube that still sticks to the pads."""
        st, d = self._settings, self._data
        cube = self.state.held
        if cube is not None:
            d.eq_active[self._weld[cube]] = 0
        d.ctrl[self._actuator] = 0.0
        self._hold_arm()
        advance(round((st.open_time + st.settle_time) / st.timestep))
        self.forget()
        if cube is not None and self.pads_touch(cube):
            self.state = GraspState(cube, self.cube_in_tcp(cube), None)
            return GraspResult(Status.STUCK, cube, f"{cube} still touches both pads")
        return GraspResult(Status.SUCCESS, cube)
