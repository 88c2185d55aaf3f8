"""The TAMP executive: plan → observe → encode → policy → DMP → IK → validate → execute → check.

Follows SPEC §8 (Urbaniak 2021, Sect. 3.3 "online action policy").
"""

from dmptamp.tamp.config import EncoderConfig, ExecutiveConfig, TampConfig
from dmptamp.tamp.encode import MovementInputs, MovementKind, encode_pick, encode_place
from dmptamp.tamp.executive import DmpTampSolver
from dmptamp.tamp.interface import SolveResult, SolveStatus, SolveTiming, TampSolver

__all__ = [
    "DmpTampSolver",
    "EncoderConfig",
    "ExecutiveConfig",
    "MovementInputs",
    "MovementKind",
    "SolveResult",
    "SolveStatus",
    "SolveTiming",
    "TampConfig",
    "TampSolver",
    "encode_pick",
    "encode_place",
]
