"""The obstacle encoder of design.md §8.2–8.3: fixed cases and properties (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from dmptamp.tamp.config import EncoderConfig
from dmptamp.tamp.encode import (
    EncodeError,
    MovementKind,
    encode_pick,
    encode_place,
    encode_place_arrays,
    marked_boundaries,
    round_half_away,
    steepness,
    vertex_segments,
)

TRAINED_RL = tuple(round(0.1 * k, 1) for k in range(1, 11))


def square(centre: tuple[float, float], side: float = 0.04, yaw: float = 0.0) -> np.ndarray:
    half = side / 2.0
    local = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(centre)


def test_round_half_away_from_zero() -> None:
    assert [round_half_away(x) for x in (0.5, 1.5, 2.5, -0.5, -2.5, 2.4)] == [1, 2, 3, -1, -3, 2]


def test_steepness_spans_the_ten_classes() -> None:
    assert steepness([10]) == pytest.approx(0.1)
    assert steepness([11]) == pytest.approx(0.1)
    assert steepness([1]) == pytest.approx(1.0)
    assert steepness([20]) == pytest.approx(1.0)
    assert steepness([5, 10]) == pytest.approx(0.6)


def test_cube_in_the_middle_of_a_two_cell_move() -> None:
    # start (0, 0) -> goal (0.2, 0), a standard cube at (0.1, 0): vertices at x = 0.08 and 0.12
    # fall into segments 9 and 13, marking 8, 9, 12, 13 -> r_L = round(2.5)/10 = 0.3.
    rng = np.random.default_rng(0)
    inputs = encode_place(
        np.array([0.0, 0.0, 0.02]),
        np.array([0.2, 0.0, 0.02]),
        {"cube2": square((0.1, 0.0))},
        {"cube2": 0.04},
        rng,
    )
    assert inputs.kind is MovementKind.PLACE_OBSTACLE
    assert inputs.marked == (8, 9, 12, 13)
    assert inputs.rl == pytest.approx(0.3)
    assert inputs.rc == pytest.approx(0.04 / 0.2 + 0.1)
    assert inputs.obstacles == ("cube2",)


def test_cube_beside_the_corridor_is_no_obstacle() -> None:
    rng = np.random.default_rng(0)
    inputs = encode_place(
        np.zeros(2), np.array([0.2, 0.0]), {"c": square((0.1, 0.15))}, {"c": 0.04}, rng
    )
    assert inputs.kind is MovementKind.PLACE_FREE
    assert inputs.rc == pytest.approx(0.1)
    assert inputs.rl in TRAINED_RL
    assert inputs.obstacles == ()


def test_free_place_steep_option() -> None:
    cfg = EncoderConfig(free_rl="steep")
    inputs = encode_place(
        np.zeros(2), np.array([0.1, 0.0]), {}, {}, np.random.default_rng(0), config=cfg
    )
    assert inputs.rl == 1.0


def test_vertices_in_the_end_segments_are_ignored() -> None:
    # A cube right at the start (segment 1) or the goal (segment 21) marks nothing.
    segs = vertex_segments(np.zeros(2), np.array([0.21, 0.0]), np.array([[0.001, 0.0], [0.209, 0]]))
    assert segs.tolist() == [1, 21]
    assert marked_boundaries(segs) == ()


def test_pick_inputs() -> None:
    inputs = encode_pick(np.array([0.0, 0.0, 0.3]), np.array([0.1, 0.0, 0.02]), 0.04)
    assert inputs.kind is MovementKind.PICK
    assert inputs.rl == 1.0
    assert inputs.rc == pytest.approx(0.02 / 0.1 + 0.1)


def test_coincident_start_and_goal_is_an_error() -> None:
    with pytest.raises(EncodeError, match="coincide"):
        encode_pick(np.zeros(3), np.zeros(3), 0.04)


coord = st.floats(-0.5, 0.5, allow_nan=False)
cube = st.tuples(coord, coord, st.floats(0.024, 0.048), st.floats(-np.pi, np.pi))


@settings(max_examples=60, deadline=None)
@given(
    start=st.tuples(coord, coord),
    goal=st.tuples(coord, coord),
    cubes=st.lists(cube, max_size=8),
    height=st.floats(0.032, 0.112),
    seed=st.integers(0, 2**16),
)
def test_any_scene_gives_inputs_in_range(
    start: tuple[float, float],
    goal: tuple[float, float],
    cubes: list[tuple[float, float, float, float]],
    height: float,
    seed: int,
) -> None:
    start_xy, goal_xy = np.array(start), np.array(goal)
    if np.hypot(*(goal_xy - start_xy)) < 0.05:
        return
    footprints = {f"c{i}": square((x, y), side, yaw) for i, (x, y, side, yaw) in enumerate(cubes)}
    heights = dict.fromkeys(footprints, height)
    inputs = encode_place(start_xy, goal_xy, footprints, heights, np.random.default_rng(seed))
    assert np.isfinite(inputs.rc) and inputs.rc >= 0.1 - 1e-12
    assert any(abs(inputs.rl - r) < 1e-9 for r in TRAINED_RL)
    assert set(inputs.obstacles) <= set(footprints)
    assert all(1 <= b <= 20 for b in inputs.marked)
    if inputs.kind is MovementKind.PLACE_OBSTACLE:
        assert inputs.rc == pytest.approx(height / inputs.l_d + 0.1)
        # adding one more obstacle can only keep or raise the steepness (a max over marks)
        extra = dict(footprints, extra=square(tuple((start_xy + goal_xy) / 2)))
        more = encode_place(
            start_xy, goal_xy, extra, dict(heights, extra=height), np.random.default_rng(seed)
        )
        assert more.rl >= inputs.rl - 1e-12
        assert set(inputs.obstacles) <= set(more.obstacles)
    else:
        assert inputs.marked == () and inputs.rc == pytest.approx(0.1)


@settings(max_examples=40, deadline=None)
@given(
    l_d=st.floats(0.05, 0.6),
    along=st.floats(0.0, 1.0),
    lateral=st.floats(-0.1, 0.1),
    angle=st.floats(-np.pi, np.pi),
)
def test_segment_index_follows_the_along_path_coordinate(
    l_d: float, along: float, lateral: float, angle: float
) -> None:
    u = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-u[1], u[0]])
    start = np.array([0.3, -0.2])
    point = start + along * l_d * u + lateral * n
    seg = int(vertex_segments(start, start + l_d * u, point[None])[0])
    inside = abs(lateral) <= 0.035 - 1e-9 and 1e-9 < along < 1 - 1e-9
    if inside:
        assert abs(seg - (np.floor(along * 21) + 1)) <= 1  # float ties at segment edges
    elif abs(lateral) > 0.035 + 1e-9:
        assert seg == 0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.06, 0.94), min_size=1, max_size=6), st.floats(-0.03, 0.03))
def test_continuous_steepness_puts_a_checkpoint_at_the_outermost_vertex(
    fractions: list[float], lateral: float
) -> None:
    from dmptamp.shapes.geometry import checkpoint_fractions
    from dmptamp.tamp.encode import continuous_steepness

    start, goal = np.array([0.0, 0.0]), np.array([0.21, 0.0])
    vertices = np.array([[f * 0.21, lateral] for f in fractions])
    rl = continuous_steepness(start, goal, vertices)
    segs = vertex_segments(start, goal, vertices)
    marked = marked_boundaries(segs)
    if not marked:
        assert rl is None
        return
    assert rl is not None
    # never steeper than the thesis's class (its segment's outer edge), never a class flatter
    assert steepness(marked) - 0.1 - 1e-9 <= rl <= steepness(marked) + 1e-9
    counted = [f for f, b in zip(fractions, segs.tolist(), strict=True) if 2 <= b <= 20]
    lo, hi = checkpoint_fractions(rl, exact=False)
    assert all(lo - 1e-9 <= f <= hi + 1e-9 for f in counted)  # every counted vertex between
    if rl > 0.1 + 1e-9:  # not clipped: the outermost vertex is on a checkpoint
        outer = max(counted, key=lambda f: abs(f - 0.5))
        assert min(abs(outer - lo), abs(outer - hi)) < 1e-9


def test_continuous_steepness_in_encode_place() -> None:
    rng = np.random.default_rng(0)
    start, goal = np.array([0.0, 0.0, 0.1]), np.array([0.21, 0.0, 0.1])
    cube = square((0.08, 0.0), 0.02)
    args = (start, goal, {"a": cube}, {"a": 0.04}, rng)
    classes = encode_place(*args)
    cont = encode_place(*args, config=EncoderConfig(continuous_rl=True))
    assert classes.rl in TRAINED_RL and cont.rl < classes.rl
    assert cont.rc == classes.rc and cont.marked == classes.marked


@settings(max_examples=80, deadline=None)
@given(
    start=st.tuples(coord, coord),
    goal=st.tuples(coord, coord),
    cubes=st.lists(cube, min_size=1, max_size=10),
    heights=st.lists(st.floats(0.032, 0.112), min_size=10, max_size=10),
    carried=st.integers(-1, 9),
    seed=st.integers(0, 2**16),
)
@example(  # np.hypot and math.hypot differed by an ulp here (the rule now uses math.hypot)
    start=(0.0, 0.2512339969748856),
    goal=(0.4733352638610391, -0.04035049263843493),
    cubes=[(0.0, 0.0, 0.03125, 0.0)],
    heights=[0.0625] * 10,
    carried=0,
    seed=0,
)
def test_the_compiled_pass_over_arrays_encodes_as_the_numpy_rule(
    start: tuple[float, float],
    goal: tuple[float, float],
    cubes: list[tuple[float, float, float, float]],
    heights: list[float],
    carried: int,
    seed: int,
) -> None:
    """encode_place_arrays (what the executive calls on an observation's arrays) gives the same
    inputs as encode_place on the same cubes, the carried one left out, and draws the same r_L
    from the same generator for a free corridor."""
    start_xy, goal_xy = np.array(start), np.array(goal)
    if np.hypot(*(goal_xy - start_xy)) < 0.05:
        return
    names = tuple(f"c{i}" for i in range(len(cubes)))
    corners = np.stack([square((x, y), side, yaw) for x, y, side, yaw in cubes])
    h = np.array(heights[: len(cubes)])
    carried = carried if carried < len(cubes) else -1
    keep = [i for i in range(len(cubes)) if i != carried]
    want = encode_place(
        start_xy,
        goal_xy,
        {names[i]: corners[i] for i in keep},
        {names[i]: float(h[i]) for i in keep},
        np.random.default_rng(seed),
    )
    got = encode_place_arrays(
        start_xy, goal_xy, names, corners, h, carried, np.random.default_rng(seed)
    )
    assert got == want
