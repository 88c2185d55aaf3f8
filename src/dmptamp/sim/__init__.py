"""The physics world: UR5e + Robotiq 2F-85 in MuJoCo, IK, validation, execution, physical grasp.

This is the only package that imports ``mujoco``. The thesis tied the cube to the gripper
kinematically in CoppeliaSim; here every movement is executed in MuJoCo and the cube is held by
friction between the pads (an off-by-default ``attach`` mode welds it, for comparison).

Frames and notation:

=================  ===========================================================================
world              origin at the robot base on the table top (z = ``table_height``); X away from
                   the robot along the grid's rows, Y along its columns, Z up
cell ``(r, c)``    grid cell; centre x = base_to_grid + r v_X + e_v,x,
                   y = (c - (n_cols - 1)/2) v_Y + e_v,y
L̂, Ĥ              cube side and height [m]; the success square has side L̂ + 0.01 (design.md §2)
TCP / tip          the 2F-85's ``pinch`` site, between the pads, where a grasped cube's centre sits
yaw                rotation about world Z of the gripper's closing axis from world Y [rad]; a
                   cube's yaw is folded into [-π/4, π/4)
qs                 joint trajectory, shape (n, 6) [rad] (UR5e joints, Menagerie order)
=================  ===========================================================================

Modules, one concept each:

=======================  =========================================================================
``config``               frozen scene and physics settings (:class:`SceneConfig`,
                         :class:`SimSettings`)
``scene``                the MjSpec builder: table, grid, cubes, UR5e + 2F-85
``world``                :class:`World`: build, IK, collision queries, grasp, snapshot/restore,
                         render; three parts of it are mixins in the next three modules
``world_grounding``      :meth:`World.ground`: a movement's shapes tried in order; the compiled
                         path's address table and buffers
``world_execution``      :meth:`World.execute`: tracking a joint path, stepping the physics
``world_observation``    :meth:`World.observe`: the physics state read in one compiled call
``gripper``              closing, opening and the grasp held
``execution``            joint tracking references and contact rules during execution (pure)
``observe``              cube poses and the symbolic state of design.md §8.5 on plain arrays
``ik``                   the IK solver registry (:data:`IK_SOLVERS`): closed-form UR5e, mink
``kinematics``           UR5e DH kinematics, the general closed-form IK (Hawkins 2013)
                         (numpy/numba)
``topdown``              the closed-form IK for a top-down gripper, compiled; a path's IK and
                         sweep bounds in one pass
``sweep``                sweep bounds: how far any robot point moves per path step (numba)
``validation``           :class:`Checker`: the sound swept collision check, a frozen
                         :class:`CheckContext` per movement; its compiled loops in
                         ``_check_kernels`` (one configuration), ``_check_paths`` (a path),
                         ``_check_context`` (applying a context, the entries)
``movement``             one movement's compiled path: shapes, IK, sweep bounds, validation in
                         one call
``motions``              the pick and place motion steps every solver shares; a scripted transfer
``results``              the status enum and the result types
``render``               PNG/MP4 output, offscreen renderers, the video recorder
=======================  =========================================================================

Offscreen rendering uses ``MUJOCO_GL=egl`` unless the variable is set; if no EGL library can be
loaded, ``osmesa`` is used and a warning is logged.
"""

from __future__ import annotations

import ctypes.util
import logging
import os

_log = logging.getLogger(__name__)

if "MUJOCO_GL" not in os.environ:
    if ctypes.util.find_library("EGL") is not None:
        os.environ["MUJOCO_GL"] = "egl"
    else:
        os.environ["MUJOCO_GL"] = "osmesa"
        _log.warning("no EGL library found; offscreen rendering falls back to MUJOCO_GL=osmesa")

from dmptamp.sim.config import CubeSpec, SceneConfig, SimSettings  # noqa: E402
from dmptamp.sim.ik import IK_SOLVERS  # noqa: E402
from dmptamp.sim.observe import CubePose, Observation  # noqa: E402
from dmptamp.sim.results import (  # noqa: E402
    ExecutionResult,
    GraspResult,
    IKResult,
    Status,
    ValidationResult,
)
from dmptamp.sim.validation import CheckContext, Checker  # noqa: E402
from dmptamp.sim.world import Snapshot, World  # noqa: E402

__all__ = [
    "IK_SOLVERS",
    "CheckContext",
    "Checker",
    "CubePose",
    "CubeSpec",
    "ExecutionResult",
    "GraspResult",
    "IKResult",
    "Observation",
    "SceneConfig",
    "SimSettings",
    "Snapshot",
    "Status",
    "ValidationResult",
    "World",
]
