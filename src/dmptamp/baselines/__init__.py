"""Baseline TAMP planners, behind the same :class:`~dmptamp.tamp.interface.TampSolver` interface.

``idtmp``: a Python re-implementation of IDTMP (Dantam et al., IJRR 2018) — incremental
bounded-horizon SMT task planning with Z3, action refinement with IK and OMPL's RRT-Connect against
dmptamp's MuJoCo scene, ``:state`` failure cuts and a prefix cache (``BASELINE.md``).

Notation: see :mod:`dmptamp.baselines.idtmp`.
"""
