"""What the robot sees: cube poses and the symbolic state of design.md §8.5, on plain arrays.

A cube *occupies* a cell when it stands on the table and its whole top-view footprint lies inside
the cell's success square (side L̂ + 0.01, design.md §2); a footprint that overlaps a square
without lying inside it is a *partial* overlap. Nothing here touches MuJoCo: the world passes its
cube poses in (:func:`observe`), or the addresses of its arrays (:func:`observe_world`, one
compiled call), so the rule is tested on arrays alone (``tests/sim/test_execution.py``).

An observation keeps the cubes as arrays (:class:`CubeArrays`); its ``cubes`` and ``occupancy``
mappings build their entries from them when asked.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np

from dmptamp.geometry import QUARTER_TURN
from dmptamp.sim._native import floats_at, ints_at

Cell = tuple[int, int]

# A unit square's corners, counter-clockwise (as :func:`dmptamp.geometry.footprint`).
_SQUARE = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
#: A cube counts as standing on the table when its bottom is at most this high [m].
ON_TABLE = 0.005


@dataclass(frozen=True)
class CubePose:
    """Observed pose of one cube.

    Attributes:
        pos: Centre, shape (3,) [m].
        yaw: Rotation about Z folded into [-π/4, π/4) (:func:`dmptamp.geometry.fold_yaw`) [rad].
        size: Side L̂ [m].
        height: Height Ĥ [m].
        corners: Top-view footprint, shape (4, 2) [m].
        quat: Full orientation (w, x, y, z).
    """

    pos: np.ndarray
    yaw: float
    size: float
    height: float
    corners: np.ndarray
    quat: np.ndarray


class CubeArrays:
    """The observed cubes as arrays, one row per cube in the scene's order.

    Attributes:
        names: The cubes.
        pos: Centres, shape (k, 3) [m].
        yaws: Yaws folded into [-π/4, π/4), shape (k,) [rad].
        quats: Orientations (w, x, y, z), shape (k, 4).
        sizes: Sides L̂, shape (k,) [m].
        heights: Heights Ĥ, shape (k,) [m].
        corners: Top-view footprints, shape (k, 4, 2) [m].

    Built from the arrays, or from :func:`observe_world`'s buffer (:meth:`from_buffer`), whose
    views are made when first read. Read-only by convention.
    """

    __slots__ = ("_buf", "_corners", "_pos", "_quats", "_yaws", "heights", "names", "sizes")

    def __init__(
        self,
        names: tuple[str, ...],
        pos: np.ndarray,
        yaws: np.ndarray,
        quats: np.ndarray,
        sizes: np.ndarray,
        heights: np.ndarray,
        corners: np.ndarray,
    ) -> None:
        self.names, self.sizes, self.heights = names, sizes, heights
        self._pos: np.ndarray | None = pos
        self._yaws: np.ndarray | None = yaws
        self._quats: np.ndarray | None = quats
        self._corners: np.ndarray | None = corners
        self._buf: np.ndarray | None = None

    @classmethod
    def from_buffer(
        cls, names: tuple[str, ...], buf: np.ndarray, sizes: np.ndarray, heights: np.ndarray
    ) -> CubeArrays:
        """The cubes of :func:`observe_world`'s float buffer."""
        out = cls.__new__(cls)
        out.names, out.sizes, out.heights, out._buf = names, sizes, heights, buf
        out._pos = out._yaws = out._quats = out._corners = None
        return out

    def _view(self, start: int, width: int) -> np.ndarray:
        assert self._buf is not None
        k = len(self.names)
        o = 9 + start * k
        return self._buf[o : o + width * k]

    @property
    def pos(self) -> np.ndarray:
        """Centres, shape (k, 3) [m]."""
        if self._pos is None:
            self._pos = self._view(0, 3).reshape(-1, 3)
        return self._pos

    @property
    def quats(self) -> np.ndarray:
        """Orientations (w, x, y, z), shape (k, 4)."""
        if self._quats is None:
            self._quats = self._view(3, 4).reshape(-1, 4)
        return self._quats

    @property
    def yaws(self) -> np.ndarray:
        """Folded yaws, shape (k,) [rad]."""
        if self._yaws is None:
            self._yaws = self._view(7, 1)
        return self._yaws

    @property
    def corners(self) -> np.ndarray:
        """Footprints, shape (k, 4, 2) [m]."""
        if self._corners is None:
            self._corners = self._view(8, 8).reshape(-1, 4, 2)
        return self._corners


class CubePoses(Mapping[str, CubePose]):
    """Cube name -> :class:`CubePose`, each built from :class:`CubeArrays` when first asked."""

    __slots__ = ("_arrays", "_index", "_made")

    def __init__(self, arrays: CubeArrays, index: Mapping[str, int]) -> None:
        self._arrays = arrays
        self._index = index
        self._made: dict[str, CubePose] = {}

    def __getitem__(self, name: str) -> CubePose:
        pose = self._made.get(name)
        if pose is None:
            i = self._index[name]
            a = self._arrays
            pose = CubePose(
                pos=a.pos[i],
                yaw=float(a.yaws[i]),
                size=float(a.sizes[i]),
                height=float(a.heights[i]),
                corners=a.corners[i],
                quat=a.quats[i],
            )
            self._made[name] = pose
        return pose

    def __iter__(self) -> Iterator[str]:
        return iter(self._arrays.names)

    def __len__(self) -> int:
        return len(self._arrays.names)

    def __repr__(self) -> str:
        return f"CubePoses({dict(self)!r})"


class Occupancy(Mapping[Cell, "str | None"]):
    """Cell -> the cube occupying it (or None), from each cell's occupant index
    (``occupant[offset + j]`` for cell j, -1 for none; a buffer of :func:`observe_world` or an
    int array)."""

    __slots__ = ("_cells", "_index", "_names", "_occupant", "_offset", "_placement")

    def __init__(
        self,
        cells: Sequence[Cell],
        index: Mapping[Cell, int],
        names: Sequence[str],
        occupant: np.ndarray,
        offset: int = 0,
    ) -> None:
        self._cells = cells
        self._index = index
        self._names = names
        self._occupant = occupant
        self._offset = offset
        self._placement: dict[str, Cell] | None = None

    def __getitem__(self, cell: Cell) -> str | None:
        k = int(self._occupant[self._offset + self._index[cell]])
        return self._names[k] if k >= 0 else None

    def __iter__(self) -> Iterator[Cell]:
        return iter(self._cells)

    def __len__(self) -> int:
        return len(self._cells)

    def __repr__(self) -> str:
        return f"Occupancy({dict(self)!r})"

    def placement(self) -> dict[str, Cell]:
        """Cube -> the cell it occupies, for every cube that occupies one (a new dict; worked out
        once per observation, which the executive asks several times)."""
        if self._placement is None:
            names, cells, o = self._names, self._cells, self._offset
            occupant = self._occupant.tolist()
            self._placement = {
                names[int(occupant[o + j])]: c for j, c in enumerate(cells) if occupant[o + j] >= 0
            }
        return dict(self._placement)


@dataclass(frozen=True)
class Observation:
    """What the robot sees: cube poses, TCP, joints, and the symbolic state (design.md §8.5).

    Attributes:
        cubes: Cube name -> pose.
        tip: TCP position, shape (3,) [m].
        q: Arm joints, shape (6,) [rad].
        held: The cube in the gripper, if any.
        occupancy: Cell -> the cube whose whole footprint lies in the cell's square, or None.
        partial: ``(cube, cell)`` pairs where a cube's footprint overlaps a cell square partly.
        arrays: The cubes as arrays (the poses ``cubes`` gives), or None.
    """

    cubes: Mapping[str, CubePose]
    tip: np.ndarray
    q: np.ndarray
    held: str | None
    occupancy: Mapping[Cell, str | None]
    partial: tuple[tuple[str, Cell], ...]
    arrays: CubeArrays | None = field(default=None, repr=False, compare=False)

    def placement(self) -> dict[str, Cell]:
        """Cube -> the cell it occupies, for every cube that occupies one."""
        if isinstance(self.occupancy, Occupancy):
            return self.occupancy.placement()
        return {name: cell for cell, name in self.occupancy.items() if name is not None}


def observe(
    names: Sequence[str],
    pos: np.ndarray,
    yaws: np.ndarray,
    quats: np.ndarray,
    sizes: np.ndarray,
    heights: np.ndarray,
    *,
    held: str | None,
    cells: Sequence[Cell],
    centres: np.ndarray,
    square_side: float,
    table_height: float,
    tip: np.ndarray,
    q: np.ndarray,
) -> Observation:
    """The observation of cubes at the given poses.

    Args:
        names: Cube names, k of them.
        pos: Cube centres, shape (k, 3) [m].
        yaws: Cube yaws about Z (any representative), shape (k,) [rad].
        quats: Cube orientations (w, x, y, z), shape (k, 4).
        sizes: Sides L̂, shape (k,) [m].
        heights: Heights Ĥ, shape (k,) [m].
        held: The cube in the gripper (never occupies a cell), or None.
        cells: The grid's cells, m of them.
        centres: Cell centres, shape (m, 2) [m].
        square_side: Side of the success square [m].
        table_height: Height of the table top [m].
        tip: TCP position, shape (3,) [m].
        q: Arm joints, shape (6,) [rad].
    """
    names = tuple(names)
    i_held = -1 if held is None else names.index(held)
    sizes = np.ascontiguousarray(sizes, dtype=float)
    corners, occupant, overlaps = _occupancy_kernel(
        np.ascontiguousarray(pos, dtype=float),
        np.ascontiguousarray(yaws, dtype=float),
        np.ascontiguousarray(_SQUARE[:, 0] * sizes[:, None] / 2),
        np.ascontiguousarray(_SQUARE[:, 1] * sizes[:, None] / 2),
        np.ascontiguousarray(heights, dtype=float),
        i_held,
        np.ascontiguousarray(centres, dtype=float),
        square_side / 2,
        table_height + ON_TABLE,
    )
    arrays = CubeArrays(
        names,
        np.asarray(pos, dtype=float),
        _fold(np.ascontiguousarray(yaws, dtype=float)),
        np.asarray(quats, dtype=float),
        sizes,
        np.asarray(heights, dtype=float),
        corners,
    )
    cells = tuple(cells)
    occupancy = Occupancy(cells, {c: j for j, c in enumerate(cells)}, names, occupant)
    partial = tuple((names[k], cells[c]) for k, c in overlaps.tolist())
    cubes = CubePoses(arrays, {n: i for i, n in enumerate(names)})
    return Observation(cubes, np.asarray(tip), np.asarray(q), held, occupancy, partial, arrays)


@numba.njit(cache=True, error_model="numpy")
def _fold(yaws: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """:func:`dmptamp.geometry.fold_yaw` of each yaw (Python's float modulo)."""
    out = np.empty(yaws.shape[0])
    for i in range(yaws.shape[0]):
        out[i] = (yaws[i] + QUARTER_TURN / 2) % QUARTER_TURN - QUARTER_TURN / 2
    return out


@numba.njit(cache=True, error_model="numpy")
def _occupancy_kernel(
    pos: np.ndarray,
    yaws: np.ndarray,
    fx: np.ndarray,
    fy: np.ndarray,
    heights: np.ndarray,
    held: int,
    centres: np.ndarray,
    half: float,
    on_table: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Each cube's footprint corners, each cell's occupant (a cube standing on the table with all
    four corners inside the cell's square, or -1), and the (cube, cell) pairs of partial overlaps
    (separating-axis test of the two squares). A square's corners and axes are the same set at
    every quarter turn, so any representative of a cube's yaw gives the same answer."""
    k, m = pos.shape[0], centres.shape[0]
    corners = np.empty((k, 4, 2))
    occupant = np.full(m, -1, dtype=np.int64)
    overlaps = np.empty((k * m, 2), dtype=np.int64)
    n_over = 0
    for i in range(k):
        c, s = math.cos(yaws[i]), math.sin(yaws[i])
        for v in range(4):
            corners[i, v, 0] = pos[i, 0] + c * fx[i, v] - s * fy[i, v]
            corners[i, v, 1] = pos[i, 1] + s * fx[i, v] + c * fy[i, v]
        # on the table: not held, not lifted, not lying on another cube
        if i == held or pos[i, 2] - heights[i] / 2 > on_table:
            continue
        lo_x, hi_x = corners[i, :, 0].min(), corners[i, :, 0].max()
        lo_y, hi_y = corners[i, :, 1].min(), corners[i, :, 1].max()
        for j in range(m):
            cx, cy = centres[j, 0], centres[j, 1]
            if lo_x >= cx - half and hi_x <= cx + half and lo_y >= cy - half and hi_y <= cy + half:
                occupant[j] = i
                continue
            box_x = lo_x < cx + half and hi_x > cx - half
            if not (box_x and lo_y < cy + half and hi_y > cy - half):
                continue  # the footprint's box misses the square
            # the square's axes passed; the footprint's own axes decide
            separated = False
            for ax, ay in ((c, s), (-s, c)):
                a_lo, a_hi = np.inf, -np.inf
                for v in range(4):
                    t = corners[i, v, 0] * ax + corners[i, v, 1] * ay
                    a_lo, a_hi = min(a_lo, t), max(a_hi, t)
                b_lo, b_hi = np.inf, -np.inf
                for sx, sy in ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)):
                    t = (cx + sx * half) * ax + (cy + sy * half) * ay
                    b_lo, b_hi = min(b_lo, t), max(b_hi, t)
                if a_hi <= b_lo or b_hi <= a_lo:
                    separated = True
            if not separated:
                overlaps[n_over, 0], overlaps[n_over, 1] = i, j
                n_over += 1
    return corners, occupant, overlaps[:n_over]


# The address table of :func:`observe_world` (the world fills it): MuJoCo's arrays, then the
# scene's own.
(
    A_XPOS, A_XMAT, A_XQUAT, A_SITE_XPOS, A_QPOS, A_NBODY, A_NSITE, A_NQ, A_TCP, A_ARM_QADR,
    A_BODIES, A_NCUBES, A_SIZES, A_HEIGHTS, A_CENTRES, A_NCELLS, A_CONSTS, N_ADDRESSES,
) = range(18)  # fmt: skip
#: Constants of :func:`observe_world`: half the success square's side, the "on the table" height.
C_HALF, C_ON_TABLE = 0, 1


@numba.njit(cache=True, error_model="numpy")
def observe_world(tab: np.ndarray, held: int) -> np.ndarray:  # pragma: no cover
    """:func:`observe` on the world's arrays reached by address, in one call.

    Returns:
        One float buffer (one array to hand back: each costs the call its own boxing): the TCP
        (3), the arm's joints (6), then the cubes' centres (3k), quaternions (4k), folded yaws
        (k) and footprints (8k), each cell's occupant index (m, -1 for none), the number of
        partial overlaps and their (cube, cell) index pairs.
    """
    nb, k, m = tab[A_NBODY], tab[A_NCUBES], tab[A_NCELLS]
    xpos = floats_at(tab[A_XPOS], 3 * nb).reshape((nb, 3))
    xmat = floats_at(tab[A_XMAT], 9 * nb).reshape((nb, 9))
    xquat = floats_at(tab[A_XQUAT], 4 * nb).reshape((nb, 4))
    site = floats_at(tab[A_SITE_XPOS], 3 * tab[A_NSITE]).reshape((tab[A_NSITE], 3))
    qpos = floats_at(tab[A_QPOS], tab[A_NQ])
    qadr = ints_at(tab[A_ARM_QADR], 6)
    bodies = ints_at(tab[A_BODIES], k)
    sizes = floats_at(tab[A_SIZES], k)
    heights = floats_at(tab[A_HEIGHTS], k)
    centres = floats_at(tab[A_CENTRES], 2 * m).reshape((m, 2))
    consts = floats_at(tab[A_CONSTS], 2)
    pos = np.empty((k, 3))
    yaws = np.empty(k)
    fx = np.empty((k, 4))
    fy = np.empty((k, 4))
    for i in range(k):
        b = bodies[i]
        pos[i] = xpos[b]
        yaws[i] = math.atan2(xmat[b, 3], xmat[b, 0])
        for v in range(4):
            fx[i, v] = _SQUARE[v, 0] * sizes[i] / 2
            fy[i, v] = _SQUARE[v, 1] * sizes[i] / 2
    corners, occupant, overlaps = _occupancy_kernel(
        pos, yaws, fx, fy, heights, held, centres, consts[C_HALF], consts[C_ON_TABLE]
    )
    n_over = overlaps.shape[0]
    out = np.empty(9 + 16 * k + m + 1 + 2 * n_over)
    out[0:3] = site[tab[A_TCP]]
    for j in range(6):
        out[3 + j] = qpos[qadr[j]]
    out[9 : 9 + 3 * k] = pos.ravel()
    for i in range(k):
        out[9 + 3 * k + 4 * i : 9 + 3 * k + 4 * i + 4] = xquat[bodies[i]]
    out[9 + 7 * k : 9 + 8 * k] = _fold(yaws)
    o = 9 + 8 * k
    out[o : o + 8 * k] = corners.ravel()
    o += 8 * k
    for j in range(m):
        out[o + j] = occupant[j]
    out[o + m] = n_over
    for r in range(n_over):
        out[o + m + 1 + 2 * r] = overlaps[r, 0]
        out[o + m + 2 + 2 * r] = overlaps[r, 1]
    return out
