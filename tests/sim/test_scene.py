"""Scene configs: defaults of SPEC §2 and the errors for bad scenes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmptamp.errors import SceneError
from dmptamp.sim import CubeSpec, SceneConfig, World
from dmptamp.sim.config import generalisation_config


def test_default_scene_is_spec_section_2() -> None:
    cfg = SceneConfig()
    assert (cfg.n_rows, cfg.n_cols, cfg.pitch_x, cfg.pitch_y) == (3, 3, 0.10, 0.15)
    assert [c.name for c in cfg.cubes] == [f"cube{i}" for i in range(1, 9)]
    assert [c.cell for c in cfg.cubes] == [(r, c) for r in range(3) for c in range(3)][:8]
    assert all(c.size == 0.04 and c.height == 0.04 for c in cfg.cubes)
    assert cfg.cell_square_side == pytest.approx(0.05)
    np.testing.assert_allclose(cfg.cell_centre((1, 1)) - cfg.cell_centre((0, 0)), [0.10, 0.15])


def test_from_cells_applies_offsets() -> None:
    offsets = np.zeros((2, 3, 2))
    offsets[1, 2] = [0.01, -0.02]
    cfg = SceneConfig.from_cells(2, 3, {"a": (0, 0), "b": (1, 2)}, cell_offsets=offsets)
    base = SceneConfig.from_cells(2, 3, {"a": (0, 0), "b": (1, 2)})
    np.testing.assert_allclose(cfg.cell_centre((1, 2)) - base.cell_centre((1, 2)), [0.01, -0.02])


@pytest.mark.parametrize(
    ("cubes", "words"),
    [
        ({"a": (0, 0), "b": (0, 0)}, "overlap"),
        ({"a": (0, 3)}, "off the grid"),
        ({"a": (-1, 0)}, "off the grid"),
    ],
)
def test_bad_scenes_are_rejected(cubes: dict[str, tuple[int, int]], words: str) -> None:
    with pytest.raises(SceneError, match=words):
        SceneConfig.from_cells(3, 3, cubes)


def test_cube_larger_than_the_gripper_opening_is_rejected() -> None:
    with pytest.raises(SceneError, match="gripper"):
        SceneConfig.from_cells(3, 3, {"a": (0, 0)}, cube_size=0.09, pitch_x=0.2, pitch_y=0.2)


def test_cube_leaving_its_cell_is_rejected() -> None:
    with pytest.raises(SceneError, match="off the grid"):
        SceneConfig(cubes=(CubeSpec("a", (0, 0), offset=(0.04, 0.0)),))


def test_unreachable_cells_are_named() -> None:
    cfg = SceneConfig.from_cells(12, 3, {"a": (0, 0)})
    with pytest.raises(SceneError, match=r"\(11, 0\)"):
        World(cfg)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_generalisation_scenes_are_valid_and_in_range(seed: int) -> None:
    cfg = generalisation_config(np.random.default_rng(seed))
    sizes = {c.size for c in cfg.cubes}
    heights = {c.height for c in cfg.cubes}
    assert len(sizes) == 1 and len(heights) == 1
    (size,), (height,) = sizes, heights
    assert 0.6 * 0.04 <= size <= 1.2 * 0.04
    assert 0.8 * 0.04 <= height <= 2.8 * 0.04
    bound = 0.10 / 2 - size - 0.001
    assert all(abs(dx) <= bound + 1e-12 and abs(dy) <= bound + 1e-12 for dx, dy in cfg.cell_offsets)
    cfg.validate()


def test_generalisation_scene_is_reproducible() -> None:
    a = generalisation_config(np.random.default_rng(3))
    b = generalisation_config(np.random.default_rng(3))
    assert a == b
