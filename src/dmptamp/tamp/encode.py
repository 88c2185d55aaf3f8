"""Obstacle encoding: a movement's scene → the shape policy's inputs (r_c, r_L).

The rule in numpy (:func:`vertex_segments`, :func:`marked_boundaries`, :func:`steepness`), and
one compiled pass of the same rule over an observation's arrays (:func:`encode_place_arrays`,
what the executive calls: a test checks that the two agree).

Follows design.md §8.2–8.3 (Urbaniak 2021, Sect. 3.3; MATLAB ``getObstacleParams``):

* A corridor of half-width ``w`` (0.035 m) runs along the horizontal segment start→goal of length
  l_D, split into 21 equal segments (b = 1..21, segment b spans along-path coordinates
  [(b−1)·l_D/21, b·l_D/21)).
* Every cube except the carried one whose top-view footprint (a square of side L̂ rotated by its
  yaw, given by its 4 corners) has a vertex inside the corridor is an obstacle. For segments
  b = 2..20 holding such a vertex, boundaries b − 1 and b are marked (segments 1 and 21 touch the
  start and the goal, where the moving cube itself is).
* With marks: r_L = max over marked b of round(|b − 10.5|)/10, rounding half away from zero, so a
  mark next to the middle gives 0.1 and one next to an end gives 1.0; r_c = Ĥ/l_D + c_clear with Ĥ
  the tallest obstacle's height.
* Without marks: r_c = c_clear and r_L drawn uniformly from the trained values (``free_rl =
  "random"``) or 1.0 (``"steep"``).
* Pick: r_L = 1, r_c = h_grasp/l_D + c_clear with h_grasp = Ĥ/2 (the neighbouring cube tops above
  the grasp point).

Notation:

==========  ============================================================
symbol      meaning
==========  ============================================================
y0, g       movement start and goal, world XY [m]
l_D         horizontal start→goal distance [m]
w           corridor half-width [m]
b           segment / boundary index along the path (1-based)
Ĥ           obstacle height [m]
==========  ============================================================
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numba
import numpy as np

from dmptamp.errors import InputError, TampError
from dmptamp.tamp.config import EncoderConfig

if TYPE_CHECKING:
    from dmptamp.shapes.qp import Corridor


class CubeLike(Protocol):
    """What the corridor needs of an observed cube (``dmptamp.sim.CubePose``)."""

    @property
    def corners(self) -> np.ndarray: ...

    @property
    def pos(self) -> np.ndarray: ...

    @property
    def height(self) -> float: ...


#: The ten steepness classes the thesis trains (design.md §6).
TRAINED_RL: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


class EncodeError(TampError, InputError):
    """A movement cannot be encoded (start equals goal, malformed footprints)."""


class MovementKind(enum.Enum):
    """Which of design.md §9's classes a movement belongs to."""

    PICK = "pick"
    PLACE_OBSTACLE = "place_obstacle"
    PLACE_FREE = "place_free"


@dataclass(frozen=True)
class MovementInputs:
    """The shape policy's inputs for one movement and how they came about.

    Attributes:
        kind: Pick, place over obstacles or place without obstacles.
        rc: Height-to-length ratio r_c requested of the policy.
        rl: Steepness r_L requested of the policy.
        l_d: Horizontal start→goal distance [m].
        obstacles: Names of the cubes found in the corridor.
        marked: Marked boundaries b (sorted), empty without obstacles.
        obstacle_height: Ĥ used for r_c [m] (h_grasp for a pick, 0 for a free place).
    """

    kind: MovementKind
    rc: float
    rl: float
    l_d: float
    obstacles: tuple[str, ...] = ()
    marked: tuple[int, ...] = ()
    obstacle_height: float = 0.0


def round_half_away(x: float) -> int:
    """Round to the nearest integer, halves away from zero (MATLAB's ``round``)."""
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def _frame(start_xy: np.ndarray, goal_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    delta = np.asarray(goal_xy, dtype=float)[:2] - np.asarray(start_xy, dtype=float)[:2]
    # math.hypot as encode_place_arrays (np.hypot may differ from it by an ulp)
    l_d = math.hypot(float(delta[0]), float(delta[1]))
    if not np.isfinite(l_d) or l_d <= 0.0:
        raise EncodeError(f"start and goal coincide in XY (l_D = {l_d}); nothing to encode")
    u = delta / l_d
    n = np.array([-u[1], u[0]])
    return u, n, l_d


def vertex_segments(
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    vertices: np.ndarray,
    *,
    half_width: float = 0.035,
    n_segments: int = 21,
) -> np.ndarray:
    """Segment index of every vertex inside the corridor, 0 for vertices outside.

    Args:
        start_xy: Movement start, shape (2,) or (3,) [m] (only XY is used).
        goal_xy: Movement goal, shape (2,) or (3,) [m].
        vertices: Points to test, shape (..., 2) [m].
        half_width: Corridor half-width [m].
        n_segments: Number of equal segments along the path.

    Returns:
        Integer array of shape ``vertices.shape[:-1]``: b in 1..n_segments inside, 0 outside.
    """
    u, n, l_d = _frame(np.asarray(start_xy, float)[:2], np.asarray(goal_xy, float)[:2])
    rel = np.asarray(vertices, dtype=float) - np.asarray(start_xy, dtype=float)[:2]
    along = rel @ u
    lateral = rel @ n
    inside = (along >= 0.0) & (along <= l_d) & (np.abs(lateral) <= half_width)
    seg = np.floor(along / l_d * n_segments).astype(int) + 1
    seg = np.clip(seg, 1, n_segments)  # the goal itself (along = l_D) belongs to the last segment
    return np.where(inside, seg, 0)


def continuous_steepness(
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    vertices: np.ndarray,
    *,
    half_width: float = 0.035,
    n_segments: int = 21,
) -> float | None:
    """The continuous r_L whose checkpoint lies exactly at the outermost obstacle vertex.

    The checkpoints of r_L sit at the fractions (11 − 10 r_L)/21 and (10 + 10 r_L)/21 of l_D
    (21 segments; design.md §5), so a vertex at along-path fraction f lies between them when
    r_L ≥ (|21 f − 10.5| + 0.5)/10. The thesis's class (:func:`steepness`) is
    that value rounded up to the outer edge of the vertex's segment; this is the value itself,
    over the vertices that :func:`marked_boundaries` counts (inside the corridor, segments
    2..n − 1), clipped to [0.1, 1].

    Returns:
        r_L, or None when no vertex counts.
    """
    _, _, l_d = _frame(np.asarray(start_xy, float)[:2], np.asarray(goal_xy, float)[:2])
    segs = vertex_segments(
        start_xy, goal_xy, vertices, half_width=half_width, n_segments=n_segments
    ).ravel()
    counted = (segs >= 2) & (segs <= n_segments - 1)
    if not counted.any():
        return None
    u, _, _ = _frame(np.asarray(start_xy, float)[:2], np.asarray(goal_xy, float)[:2])
    rel = np.asarray(vertices, float).reshape(-1, 2) - np.asarray(start_xy, float)[:2]
    fractions = (rel @ u)[counted] / l_d
    n_classes = (n_segments - 1) // 2
    centre = n_segments / 2.0
    rl = (np.abs(n_segments * fractions - centre).max() + 0.5) / n_classes
    return float(min(max(rl, 1.0 / n_classes), 1.0))


def marked_boundaries(segments: np.ndarray, n_segments: int = 21) -> tuple[int, ...]:
    """Boundaries b − 1 and b for every occupied segment b in 2..n_segments − 1 (sorted)."""
    occupied = {b for b in np.ravel(segments).tolist() if 2 <= b <= n_segments - 1}
    return tuple(sorted({m for b in occupied for m in (b - 1, b)}))


def steepness(marked: Sequence[int], n_segments: int = 21) -> float:
    """r_L = max over marked b of round(|b − centre|)/10 with centre = (n_segments − 1)/2 + 0.5.

    For 21 segments the centre is 10.5 and the result lies in {0.1, …, 1.0}.
    """
    if not marked:
        raise EncodeError("steepness needs at least one marked boundary")
    centre = n_segments / 2.0
    n_classes = (n_segments - 1) // 2
    return max(round_half_away(abs(b - centre)) for b in marked) / n_classes


def encode_place(
    start: np.ndarray,
    goal: np.ndarray,
    footprints: Mapping[str, np.ndarray],
    heights: Mapping[str, float],
    rng: np.random.Generator,
    *,
    trained_rl: Sequence[float] = TRAINED_RL,
    config: EncoderConfig | None = None,
) -> MovementInputs:
    """Encode a place movement (design.md §8.2–8.3).

    Args:
        start: Movement start (the tip holding the cube), shape (2,) or (3,) [m].
        goal: Target cell centre, shape (2,) or (3,) [m].
        footprints: Cube name -> footprint corners, shape (4, 2) [m], every cube except the
            carried one.
        heights: Cube name -> cube height [m] (for Ĥ).
        rng: Draws r_L when the corridor is free and ``free_rl == "random"``.
        trained_rl: The policy's trained r_L values (a free place draws from them).
        config: Encoder constants (defaults: the thesis's).

    Returns:
        The movement's inputs; ``kind`` is PLACE_OBSTACLE when boundaries were marked.
    """
    cfg = config or EncoderConfig()
    _, _, l_d = _frame(np.asarray(start, float)[:2], np.asarray(goal, float)[:2])
    names = list(footprints)
    if names:
        corners = np.stack([np.asarray(footprints[k], dtype=float) for k in names])
        if corners.ndim != 3 or corners.shape[1:] != (4, 2):
            raise EncodeError(f"footprints must each have shape (4, 2), got {corners.shape[1:]}")
        segs = vertex_segments(
            start,
            goal,
            corners,
            half_width=cfg.corridor_half_width,
            n_segments=cfg.n_segments,
        )
    else:
        segs = np.zeros((0, 4), dtype=int)
    rows = segs.tolist()
    per_cube = {name: marked_boundaries(rows[i], cfg.n_segments) for i, name in enumerate(names)}
    obstacles = tuple(name for name, m in per_cube.items() if m)
    marked = tuple(sorted({b for m in per_cube.values() for b in m}))
    if marked:
        h_hat = max(float(heights[name]) for name in obstacles)
        rl = steepness(marked, cfg.n_segments)
        if cfg.continuous_rl:
            found = continuous_steepness(
                start,
                goal,
                np.stack([corners[names.index(k)] for k in obstacles]),
                half_width=cfg.corridor_half_width,
                n_segments=cfg.n_segments,
            )
            rl = rl if found is None else found
        return MovementInputs(
            kind=MovementKind.PLACE_OBSTACLE,
            rc=h_hat / l_d + cfg.c_clear,
            rl=rl,
            l_d=l_d,
            obstacles=obstacles,
            marked=marked,
            obstacle_height=h_hat,
        )
    if cfg.free_rl == "random":
        rl = float(trained_rl[int(rng.integers(len(trained_rl)))])
    else:
        rl = float(max(trained_rl))
    return MovementInputs(kind=MovementKind.PLACE_FREE, rc=cfg.c_clear, rl=rl, l_d=l_d)


def encode_place_arrays(
    start: np.ndarray,
    goal: np.ndarray,
    names: Sequence[str],
    corners: np.ndarray,
    heights: np.ndarray,
    carried: int,
    rng: np.random.Generator,
    *,
    trained_rl: Sequence[float] = TRAINED_RL,
    config: EncoderConfig | None = None,
) -> MovementInputs:
    """:func:`encode_place` on arrays: every cube but the carried one, in one compiled pass.

    Args:
        start: Movement start (the tip holding the cube), shape (2,) or (3,) [m].
        goal: Target cell centre, shape (2,) or (3,) [m].
        names: Cube names, k of them.
        corners: Their footprints, shape (k, 4, 2) [m].
        heights: Their heights, shape (k,) [m].
        carried: The index of the carried cube (left out), or -1.
        rng: Draws r_L when the corridor is free and ``free_rl == "random"``.
        trained_rl: The policy's trained r_L values.
        config: Encoder constants.

    Returns:
        The same inputs as :func:`encode_place` for the cubes but the carried one.
    """
    cfg = config or EncoderConfig()
    dx, dy = float(goal[0]) - float(start[0]), float(goal[1]) - float(start[1])
    l_d = math.hypot(dx, dy)
    if not math.isfinite(l_d) or l_d <= 0.0:
        raise EncodeError(f"start and goal coincide in XY (l_D = {l_d}); nothing to encode")
    if corners.ndim != 3 or corners.shape[1:] != (4, 2) or len(corners) != len(names):
        raise EncodeError(f"corners must have shape ({len(names)}, 4, 2), got {corners.shape}")
    n_seg, k = int(cfg.n_segments), len(names)
    args = (float(start[0]), float(start[1]), dx, dy, l_d, corners, heights, int(carried),
            float(cfg.corridor_half_width), n_seg)  # fmt: skip
    if n_seg < 63 and k < 64:  # marks and obstacles fit bit masks: no arrays to hand back
        mark_bits, cube_bits, r_class, h_hat = _corridor_masks(*args)
        marked = tuple(b for b in range(n_seg + 1) if mark_bits >> b & 1)
        obstacles = tuple(names[i] for i in range(k) if cube_bits >> i & 1)
    else:
        marks, found, r_class, h_hat = _corridor_marks(*args)
        marked = tuple(b for b, m in enumerate(marks.tolist()) if m)
        obstacles = tuple(names[i] for i in found.tolist())
    if obstacles:
        return MovementInputs(
            kind=MovementKind.PLACE_OBSTACLE,
            rc=h_hat / l_d + cfg.c_clear,
            rl=r_class / ((n_seg - 1) // 2),  # as steepness(marked, n_seg)
            l_d=l_d,
            obstacles=obstacles,
            marked=marked,
            obstacle_height=h_hat,
        )
    if cfg.free_rl == "random":
        rl = float(trained_rl[int(rng.integers(len(trained_rl)))])
    else:
        rl = float(max(trained_rl))
    return MovementInputs(kind=MovementKind.PLACE_FREE, rc=cfg.c_clear, rl=rl, l_d=l_d)


@numba.njit(cache=True, error_model="numpy")
def _corridor_marks(
    x0: float,
    y0: float,
    dx: float,
    dy: float,
    l_d: float,
    corners: np.ndarray,
    heights: np.ndarray,
    carried: int,
    half_width: float,
    n_segments: int,
) -> tuple[np.ndarray, np.ndarray, int, float]:  # pragma: no cover - compiled
    """:func:`vertex_segments` and :func:`marked_boundaries` of every cube but ``carried``:
    the marked boundaries as a mask (n_segments + 1,), the obstacles' indices, the steepness
    class max round(|b - n/2|) over the marks (:func:`steepness` times its divisor) and the
    tallest obstacle's height."""
    ux, uy = dx / l_d, dy / l_d
    nx, ny = -uy, ux
    marks = np.zeros(n_segments + 1, dtype=np.bool_)
    obstacles = np.empty(corners.shape[0], dtype=np.int64)
    n_obstacles = 0
    h_hat = 0.0
    for i in range(corners.shape[0]):
        if i == carried:
            continue
        hit = False
        for v in range(4):
            rx, ry = corners[i, v, 0] - x0, corners[i, v, 1] - y0
            along = rx * ux + ry * uy
            lateral = rx * nx + ry * ny
            if not (0.0 <= along <= l_d and abs(lateral) <= half_width):
                continue
            b = min(max(math.floor(along / l_d * n_segments) + 1, 1), n_segments)
            if 2 <= b <= n_segments - 1:  # segments 1 and n hold the start and the goal cell
                marks[b - 1] = True
                marks[b] = True
                hit = True
        if hit:
            h_hat = heights[i] if n_obstacles == 0 else max(h_hat, heights[i])
            obstacles[n_obstacles] = i
            n_obstacles += 1
    centre = n_segments / 2.0
    r_class = 0
    for b in range(n_segments + 1):
        if marks[b]:
            r_class = max(r_class, math.floor(abs(b - centre) + 0.5))  # round half away from 0
    return marks, obstacles[:n_obstacles], r_class, h_hat


@numba.njit(cache=True, error_model="numpy")
def _corridor_masks(
    x0: float,
    y0: float,
    dx: float,
    dy: float,
    l_d: float,
    corners: np.ndarray,
    heights: np.ndarray,
    carried: int,
    half_width: float,
    n_segments: int,
) -> tuple[int, int, int, float]:  # pragma: no cover - compiled
    """:func:`_corridor_marks` with the marks and the obstacles as bit masks (bit b: boundary
    b; bit i: cube i), for up to 62 segments and 63 cubes."""
    marks, found, r_class, h_hat = _corridor_marks(
        x0, y0, dx, dy, l_d, corners, heights, carried, half_width, n_segments
    )
    mark_bits, cube_bits = 0, 0
    for b in range(n_segments + 1):
        if marks[b]:
            mark_bits |= 1 << b
    for i in found:
        cube_bits |= 1 << i
    return mark_bits, cube_bits, r_class, h_hat


def encode_pick(
    start: np.ndarray,
    goal: np.ndarray,
    cube_height: float,
    *,
    config: EncoderConfig | None = None,
) -> MovementInputs:
    """Encode a pick movement: r_L = 1, r_c = h_grasp/l_D + c_clear, h_grasp = Ĥ/2 (design.md §8.3).

    Args:
        start: Tip position, shape (2,) or (3,) [m].
        goal: The cube's centre, shape (2,) or (3,) [m].
        cube_height: Ĥ of the cubes [m] (the grasp sits at half of it).
        config: Encoder constants.
    """
    cfg = config or EncoderConfig()
    l_d = math.hypot(float(goal[0]) - float(start[0]), float(goal[1]) - float(start[1]))
    if not math.isfinite(l_d) or l_d <= 0.0:
        raise EncodeError(f"start and goal coincide in XY (l_D = {l_d}); nothing to encode")
    h_grasp = cube_height / 2.0
    return MovementInputs(
        kind=MovementKind.PICK,
        rc=h_grasp / l_d + cfg.c_clear,
        rl=1.0,
        l_d=l_d,
        obstacle_height=h_grasp,
    )


def movement_corridor(
    cubes: Mapping[str, CubeLike],
    *,
    moving: str | None,
    straddled: tuple[str | None, ...],
    reach: float,
    gap: float,
    clearance: float,
    table: float,
    config: EncoderConfig | None = None,
) -> Corridor:
    """What a movement's tool must clear, for the ``qp`` shapes: every cube but the carried one
    (``moving``), as footprints and tops (world z).

    Args:
        cubes: Observed cubes by name (``corners`` (4, 2), ``pos`` (3,), ``height``).
        moving: The carried cube (a place), None for a pick.
        straddled: The cubes the open gripper straddles at the start and at the goal (a pick:
            the cube just released, the cube to grasp; None where none).
        reach: How far below the TCP the moving body reaches [m].
        gap: How far from a straddled cube's centre the pads clear it sideways [m].
        clearance: Gap to keep above the obstacles [m].
        table: The table's top, z [m].
        config: Encoder constants (the corridor's half-width).
    """
    from dmptamp.shapes.qp import Corridor

    cfg = config or EncoderConfig()
    names = [k for k in cubes if k != moving]
    corners = (
        np.stack([np.asarray(cubes[k].corners, dtype=float) for k in names])
        if names
        else np.zeros((0, 4, 2))
    )
    tops = [float(cubes[k].pos[2]) + float(cubes[k].height) / 2 for k in names]
    return Corridor(
        corners=corners,
        tops=np.array(tops),
        half_width=cfg.corridor_half_width,
        reach=reach,
        clearance=clearance,
        straddled=tuple(i for i, k in enumerate(names) if k in straddled),
        gap=gap,
        table=table,
    )
