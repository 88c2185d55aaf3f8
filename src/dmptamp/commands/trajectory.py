"""``dmptamp trajectory``: the trajectory the shape policy generates for (r_c, r_L, start, goal).

Prints the waypoints ``ys`` (n_steps × 3) and the measured r_c, r_L, d_g, d_H, as a table or as
JSON (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from dmptamp.errors import InputError


class TrajectoryInputError(InputError):
    """A malformed command-line value of ``dmptamp trajectory``."""


def _point(text: str) -> np.ndarray:
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected x,y,z (three numbers in m), got {text!r}")
    return np.array(values)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``dmptamp trajectory``."""
    parser.add_argument("--policy", type=Path, default=Path("out/train"), help="policy dir")
    parser.add_argument("--rc", type=float, required=True, help="height-to-length ratio r_c")
    parser.add_argument("--rl", type=float, required=True, help="steepness r_L (a trained value)")
    parser.add_argument("--start", type=_point, required=True, help="start x,y,z [m]")
    parser.add_argument("--goal", type=_point, required=True, help="goal x,y,z [m]")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    """Load the policy, roll it out and print the trajectory and its measures."""
    from dmptamp.policy import ShapePolicy
    from dmptamp.shapes import measure_shape

    if not args.policy.exists():
        raise TrajectoryInputError(
            f"no policy at {args.policy} (run 'dmptamp train --out {args.policy}' first)"
        )
    policy = ShapePolicy.load(args.policy)
    traj = policy.rollout(args.rc, args.rl, args.start, args.goal)
    m = measure_shape(traj.ys, args.start, args.goal, args.rl, args.rc)
    if args.json:
        out = {
            "formulation": policy.formulation,
            "rc_requested": args.rc,
            "rl": m.rl,
            "rc": m.rc,
            "d_g": m.d_g,
            "d_h": m.d_h,
            "length": m.length,
            "ts": traj.ts.tolist(),
            "ys": traj.ys.tolist(),
        }
        print(json.dumps(out))
        return 0
    print(
        f"# {policy.formulation} policy, r_c requested {args.rc:g}, r_L {m.rl:g}, "
        f"l_D {m.length:.4f} m"
    )
    print(f"# measured r_c {m.rc:.4f}, d_g {m.d_g:.3e}, d_H {m.d_h:+.4f}")
    print("#   t [s]        x [m]        y [m]        z [m]")
    for t, y in zip(traj.ts, traj.ys, strict=True):
        print(f"{t:9.4f} {y[0]:12.6f} {y[1]:12.6f} {y[2]:12.6f}")
    return 0
