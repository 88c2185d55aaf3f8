"""Inverse kinematics of top-down TCP paths: the solver registry and its two adapters.

Solvers are registered by name in :data:`IK_SOLVERS`; each is a class built from an
:class:`Arm` (what IK needs of the robot) and the :class:`~dmptamp.sim.config.SimSettings`:

* ``"analytic_ur5e"`` (default): the closed-form UR5e solution of
  :mod:`dmptamp.sim.kinematics` (Hawkins 2013), every waypoint on one continuous branch;
* ``"mink"``: differential IK with mink (``FrameTask`` + ``ConfigurationLimit``, daqp),
  warm-started waypoint after waypoint, for arms without a closed form.

The gripper points straight down; its *yaw* is the rotation of its closing axis from world Y
about world Z (:func:`flange_targets`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from dmptamp.errors import Registry, SceneError
from dmptamp.sim.config import Cell, SceneConfig, SimSettings
from dmptamp.sim.kinematics import ur5e_ik_all, ur5e_ik_path
from dmptamp.sim.results import IKResult, Status
from dmptamp.sim.topdown import topdown_ik_path

MIN_TIP_HEIGHT = 0.01  # lowest TCP height above the table the reachability check asks for [m]

# TCP orientation at yaw 0: fingers close along world Y, approach straight down (columns: the
# flange's x, y, z axes in the world; the 2F-85's pads separate along the flange's x axis).
FLANGE_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class Arm:
    """What IK needs of the robot.

    Attributes:
        base2world: The arm's base frame in the world, shape (4, 4).
        flange2tcp: The TCP in the flange frame, shape (4, 4).
        joint_limits: Per joint (lower, upper), shape (6, 2) [rad].
    """

    base2world: np.ndarray
    flange2tcp: np.ndarray
    joint_limits: np.ndarray

    @property
    def world2base(self) -> np.ndarray:
        """The inverse of :attr:`base2world`, shape (4, 4)."""
        out = np.eye(4)
        out[:3, :3] = self.base2world[:3, :3].T
        out[:3, 3] = -self.base2world[:3, :3].T @ self.base2world[:3, 3]
        return out


def flange_targets(tips: np.ndarray, yaws: np.ndarray, flange2tcp: np.ndarray) -> np.ndarray:
    """Flange poses for top-down TCP targets.

    Args:
        tips: TCP positions, shape (n, 3) [m].
        yaws: Rotation of the closing axis from world Y about world Z, shape (n,) [rad].
        flange2tcp: The TCP in the flange frame, shape (4, 4).

    Returns:
        ``flange2world`` transforms, shape (n, 4, 4).
    """
    tips = np.asarray(tips, dtype=float)
    c, s = np.cos(yaws), np.sin(yaws)
    # rotation Rz(yaw) @ FLANGE_DOWN: columns (-s, c, 0), (c, s, 0), (0, 0, -1)
    T = np.zeros((len(tips), 4, 4))
    T[:, 0, 0], T[:, 0, 1] = -s, c
    T[:, 1, 0], T[:, 1, 1] = c, s
    T[:, 2, 2] = -1.0
    T[:, 3, 3] = 1.0
    # flange = tcp_pose @ inv(flange2tcp) and the TCP's rotation is the flange's times
    # flange2tcp's, so the flange sits at tip - R_flange @ t (t: the TCP in the flange frame)
    tx, ty, tz = flange2tcp[:3, 3]
    T[:, 0, 3] = tips[:, 0] + s * tx - c * ty
    T[:, 1, 3] = tips[:, 1] - c * tx - s * ty
    T[:, 2, 3] = tips[:, 2] + tz
    return T


class IKSolver(Protocol):
    """An IK solver of top-down TCP paths."""

    def solve(self, tips: np.ndarray, yaws: np.ndarray, q_start: np.ndarray) -> IKResult:
        """Joint trajectory (n, 6) for TCP positions (n, 3) and yaws (n,), starting on the branch
        nearest ``q_start`` (6,)."""
        ...


class AnalyticUR5e:
    """Closed-form UR5e IK of every waypoint, one continuous branch (:mod:`.kinematics`).

    With the arm's base upright (its axes the world's) the top-down closed form
    (:func:`~dmptamp.sim.topdown.topdown_ik_path`) solves the path; otherwise the general one
    on the flange poses (:func:`~dmptamp.sim.kinematics.ur5e_ik_path`). Both follow the same
    branch rule.
    """

    def __init__(self, arm: Arm, settings: SimSettings) -> None:
        self._arm = arm
        self._world2base = arm.world2base
        self._max_step = settings.max_ik_step
        self._upright = bool(np.allclose(arm.base2world[:3, :3], np.eye(3), atol=1e-12))
        self._tcp = np.ascontiguousarray(arm.flange2tcp[:3, 3], dtype=float)
        self._base_p = np.ascontiguousarray(arm.base2world[:3, 3], dtype=float)
        self._lo = np.ascontiguousarray(arm.joint_limits[:, 0], dtype=float)
        self._hi = np.ascontiguousarray(arm.joint_limits[:, 1], dtype=float)

    def solve(self, tips: np.ndarray, yaws: np.ndarray, q_start: np.ndarray) -> IKResult:
        if self._upright:
            qs, _, i_failed = topdown_ik_path(
                np.ascontiguousarray(tips, dtype=float), np.ascontiguousarray(yaws, dtype=float),
                self._tcp, self._base_p, np.ascontiguousarray(q_start, dtype=float), self._lo,
                self._hi, float(self._max_step),
            )  # fmt: skip
            if i_failed >= 0:
                msg = f"no continuous IK branch beyond waypoint {i_failed}"
                return IKResult(Status.IK_FAILED, np.zeros((0, 6)), int(i_failed), msg)
            return IKResult(Status.SUCCESS, qs)
        T06 = self._world2base @ flange_targets(tips, yaws, self._arm.flange2tcp)
        qs_g, i_fail, msg = ur5e_ik_path(T06, q_start, self._arm.joint_limits, self._max_step)
        if qs_g is None:
            return IKResult(Status.IK_FAILED, np.zeros((0, 6)), i_fail, msg)
        return IKResult(Status.SUCCESS, qs_g)


class MinkIK:
    """Differential IK with mink on the arm + gripper model, warm-started along the path."""

    def __init__(self, arm: Arm, settings: SimSettings) -> None:
        self._arm = arm
        self._settings = settings
        self._solver: Any = None

    def _build(self) -> Any:
        import mink
        import mujoco

        from dmptamp.sim import scene

        robot = mujoco.MjSpec.from_file(str(scene.ur5e_xml()))
        grip = mujoco.MjSpec.from_file(str(scene.robotiq_2f85_xml()))
        for s in (robot, grip):
            scene.set_options(s, self._settings)
        robot.delete(robot.key("home"))
        robot.site("attachment_site").attach_body(grip.worldbody.first_body(), "gripper/", "")
        model = robot.compile()
        cfg = mink.Configuration(model)
        task = mink.FrameTask("gripper/pinch", "site", position_cost=1.0, orientation_cost=1.0)
        return cfg, task, [mink.ConfigurationLimit(model)]

    def solve(self, tips: np.ndarray, yaws: np.ndarray, q_start: np.ndarray) -> IKResult:
        import mink

        if self._solver is None:
            self._solver = self._build()
        cfg, task, limits = self._solver
        q = cfg.q.copy()
        q[:6] = q_start
        cfg.update(q)
        T = flange_targets(tips, yaws, self._arm.flange2tcp) @ self._arm.flange2tcp
        out = np.zeros((len(tips), 6))
        dt = 0.05
        for i in range(len(tips)):
            task.set_target(mink.SE3.from_matrix(T[i]))
            for _ in range(100):
                vel = mink.solve_ik(cfg, [task], dt, "daqp", damping=1e-6, limits=limits)
                cfg.integrate_inplace(vel, dt)
                err = task.compute_error(cfg)
                if np.linalg.norm(err[:3]) < 1e-5 and np.linalg.norm(err[3:]) < 1e-4:
                    break
            else:
                return IKResult(
                    Status.IK_FAILED, np.zeros((0, 6)), i, f"mink did not converge at waypoint {i}"
                )
            out[i] = cfg.q[:6]
            if i and np.abs(out[i] - out[i - 1]).max() > self._settings.max_ik_step:
                return IKResult(
                    Status.IK_FAILED, np.zeros((0, 6)), i, f"branch jump at waypoint {i}"
                )
        return IKResult(Status.SUCCESS, out)


#: name -> IK solver class ``(arm, settings) -> IKSolver``.
IK_SOLVERS = Registry("IK solver")
IK_SOLVERS["analytic_ur5e"] = AnalyticUR5e
IK_SOLVERS["mink"] = MinkIK


def make_solver(name: str, arm: Arm, settings: SimSettings) -> IKSolver:
    """The registered solver ``name`` for ``arm`` (an unknown name lists the valid ones)."""
    cls = IK_SOLVERS.lookup(name)
    solver: IKSolver = cls(arm, settings)  # type: ignore[operator]
    return solver


def unreachable_cells(config: SceneConfig, arm: Arm) -> list[Cell]:
    """The cells whose centre is not reachable top-down at three heights and three yaws, each
    height-set on one IK branch (a grasp, a lift and an approach from above)."""
    bad: list[Cell] = []
    z0 = config.table_height
    heights = (MIN_TIP_HEIGHT, 0.10, 0.25)
    for cell in config.cells:
        xy = config.cell_centre(cell)
        tips = np.array([[xy[0], xy[1], z0 + h] for h in heights])
        reachable = True
        for yaw in (0.0, np.pi / 4, -np.pi / 4):
            T06 = arm.world2base @ flange_targets(tips, np.full(3, yaw), arm.flange2tcp)
            _, ok = ur5e_ik_all(T06)
            reachable &= bool(ok.all(axis=0).any())
        if not reachable:
            bad.append(cell)
    return bad


def home_configuration(
    arm: Arm, tip: np.ndarray, elbow_height: Callable[[np.ndarray], float]
) -> np.ndarray:
    """Home joints for a top-down TCP at ``tip`` (3,) [m]: of the IK branches, the one with the
    highest elbow, ``elbow_height(q)`` [m].

    The two wrist-flip branches of one arm posture share their elbow, so the comparison is a tie
    decided by how ``elbow_height`` rounds; the first branch in :data:`BRANCH_SIGNS` order wins
    among exact ties.

    Raises:
        SceneError: If no branch reaches ``tip``.
    """
    T06 = arm.world2base @ flange_targets(np.asarray(tip, float)[None], np.zeros(1), arm.flange2tcp)
    qs_all, ok = ur5e_ik_all(T06)
    best, best_z = None, -np.inf
    for b in np.flatnonzero(ok[0]):
        z = elbow_height(qs_all[0, b])
        if z > best_z:
            best, best_z = qs_all[0, b], z
    if best is None:
        raise SceneError(f"home TCP {tip} is unreachable with a top-down gripper")
    return np.asarray(best)
