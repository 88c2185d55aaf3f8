"""dmptamp: task and motion planning of pick-and-place with learned DMP shape policies.

A symbolic planner decides which cube goes where; a learned shape policy maps two numbers
describing the obstacles between start and goal, (r_c, r_L), to the forcing-term weights of a
Dynamic Movement Primitive, which turns every action into a trajectory without search. Everything
runs in MuJoCo (UR5e + Robotiq 2F-85).

The system follows D. Urbaniak, *Blending Task and Motion Planning using Learning from
Demonstration and Reinforcement Learning*, master's thesis, TU Munich, 2021 (``docs/design.md``).

The main nouns are importable from the package itself; each is loaded on first use, so
``import dmptamp`` stays light (no simulator, no planner)::

    import numpy as np
    import dmptamp

    task = dmptamp.random_task(np.random.default_rng(0))
    world = dmptamp.World.for_task(task)
    result = dmptamp.DmpTampSolver(dmptamp.default_policy()).solve(
        task, world, np.random.default_rng(0)
    )
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0.dev0"

from dmptamp._kernel_cache import drop_stale as _drop_stale

_drop_stale()  # numba's cache of the compiled kernels, consistent across modules

#: name -> the module that defines it.
_EXPORTS = {
    "DmpTampSolver": "dmptamp.tamp",
    "SolveResult": "dmptamp.tamp",
    "SolveStatus": "dmptamp.tamp",
    "TampConfig": "dmptamp.tamp",
    "World": "dmptamp.sim",
    "SceneConfig": "dmptamp.sim",
    "SimSettings": "dmptamp.sim",
    "Task": "dmptamp.symbolic",
    "PickPlace": "dmptamp.symbolic",
    "random_task": "dmptamp.symbolic",
    "plan_task": "dmptamp.symbolic",
    "load_task_file": "dmptamp.symbolic",
    "ShapePolicy": "dmptamp.policy",
    "default_policy": "dmptamp.policy",
    "run_experiment": "dmptamp.bench.experiments",
    "make_tasks": "dmptamp.bench.experiments",
    "ExperimentResult": "dmptamp.bench.experiments",
    "run_comparison": "dmptamp.bench.compare",
}

__all__ = [
    "DmpTampSolver",
    "ExperimentResult",
    "PickPlace",
    "SceneConfig",
    "ShapePolicy",
    "SimSettings",
    "SolveResult",
    "SolveStatus",
    "TampConfig",
    "Task",
    "World",
    "__version__",
    "default_policy",
    "load_task_file",
    "make_tasks",
    "plan_task",
    "random_task",
    "run_comparison",
    "run_experiment",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dmptamp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


if TYPE_CHECKING:
    from dmptamp.bench.compare import run_comparison
    from dmptamp.bench.experiments import ExperimentResult, make_tasks, run_experiment
    from dmptamp.policy import ShapePolicy, default_policy
    from dmptamp.sim import SceneConfig, SimSettings, World
    from dmptamp.symbolic import PickPlace, Task, load_task_file, plan_task, random_task
    from dmptamp.tamp import DmpTampSolver, SolveResult, SolveStatus, TampConfig
