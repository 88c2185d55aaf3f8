"""The TAMP executive: plan → observe → encode → policy → DMP → IK → validate → execute → check.

Follows SPEC §8 (Urbaniak 2021, Sect. 3.3 "online action policy").
"""

from dmptamp.tamp.interface import SolveResult, SolveStatus, SolveTiming, TampSolver

__all__ = ["SolveResult", "SolveStatus", "SolveTiming", "TampSolver"]
