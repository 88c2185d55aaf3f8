"""Scene configs: defaults of design.md §2 and the errors for bad scenes."""

import dataclasses
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmptamp.bench.experiments import draw_variation
from dmptamp.config import apply_overrides, load_toml
from dmptamp.errors import ConfigError, RegistryError, SceneError
from dmptamp.sim import CubeSpec, SceneConfig, SimSettings, World, scene
from dmptamp.sim import world as world_module


def _generalisation_scene(rng: np.random.Generator) -> SceneConfig:
    """A generalisation-experiment scene (design.md §9) with the default cube cells."""
    return draw_variation(rng).scene(3, 3, {c.name: c.cell for c in SceneConfig().cubes})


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
    cfg = _generalisation_scene(np.random.default_rng(seed))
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
    a = _generalisation_scene(np.random.default_rng(3))
    b = _generalisation_scene(np.random.default_rng(3))
    assert a == b


def test_scene_and_settings_load_from_toml(tmp_path: Path) -> None:
    path = tmp_path / "scene.toml"
    path.write_text(
        "n_rows = 2\nn_cols = 2\n"
        '[[cubes]]\nname = "a"\ncell = [0, 1]\nsize = 0.03\n'
        '[[cubes]]\nname = "b"\ncell = [1, 0]\nyaw = 0.3\n',
        encoding="utf-8",
    )
    cfg = load_toml(SceneConfig, path)
    assert [c.name for c in cfg.cubes] == ["a", "b"]
    assert cfg.cubes[0].cell == (0, 1) and cfg.cubes[1].yaw == pytest.approx(0.3)
    assert cfg.cell_square_side == pytest.approx(0.05)
    settings = apply_overrides(SimSettings(), ["grasp_mode=attach", "timestep=0.001"])
    assert settings.grasp_mode == "attach" and settings.timestep == 0.001


@pytest.mark.parametrize("override", ["timestep=0", "grasp_mode=glue", "sweep_margin=-1"])
def test_bad_settings_are_rejected(override: str) -> None:
    with pytest.raises(ConfigError):
        apply_overrides(SimSettings(), [override])


def test_unknown_ik_solver_lists_the_valid_ones() -> None:
    with pytest.raises(RegistryError, match="analytic_ur5e, mink"):
        World(settings=SimSettings(ik_solver="trac_ik"))


def _other_placement(config: SceneConfig) -> SceneConfig:
    """``config`` with its cubes moved to the cells in reverse order and turned by 0.3 rad."""
    cells = [c.cell for c in config.cubes][::-1]
    cubes = tuple(
        dataclasses.replace(c, cell=cell, yaw=0.3)
        for c, cell in zip(config.cubes, cells, strict=True)
    )
    return dataclasses.replace(config, cubes=cubes)


@pytest.mark.parametrize("seed", [None, 3])
def test_a_model_compiled_for_other_cube_poses_is_placed_into_the_scenes_own_model(
    seed: int | None,
) -> None:
    """place_cubes makes a model of the same structure equal, array for array, to the one
    compiled from the scene itself (the standard scene, and a generalisation scene)."""
    base = SceneConfig() if seed is None else _generalisation_scene(np.random.default_rng(seed))
    other = _other_placement(base)
    assert scene.structure_key(other) == scene.structure_key(base)
    settings_ = SimSettings()
    model = scene.build_spec(base, settings_).compile()
    own = scene.build_spec(other, settings_).compile()
    differing = [
        name
        for name in dir(own)
        if not name.startswith("_")
        and isinstance(getattr(own, name), np.ndarray)
        and not np.array_equal(getattr(model, name), getattr(own, name))
    ]
    assert "body_pos" in differing and "qpos0" in differing
    scene.place_cubes(model, other)
    for name in differing:
        np.testing.assert_array_equal(getattr(model, name), getattr(own, name), err_msg=name)
    assert scene.structure_key(_generalisation_scene(np.random.default_rng(4))) != (
        scene.structure_key(base)
    )


def test_worlds_of_one_scene_structure_share_one_compiled_model(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Worlds whose scenes differ only in where the cubes stand compile once; the compiled
    models kept stay at most MAX_COMPILED, the least recently used dropped."""
    monkeypatch.setattr(world_module, "_compiled_models", OrderedDict())
    base = SceneConfig()
    first, second = World(base), World(_other_placement(base))
    cached = world_module._compiled_models
    assert len(cached) == 1
    (model,) = cached.values()
    assert first.model is not model and second.model is not model  # private copies
    np.testing.assert_array_equal(first.model.qpos0, model.qpos0)
    assert not np.array_equal(second.model.qpos0, model.qpos0)
    monkeypatch.setattr(world_module, "MAX_COMPILED", 1)
    other = _generalisation_scene(np.random.default_rng(5))
    world_module._compiled(other, SimSettings())
    assert list(cached) == [(scene.structure_key(other), SimSettings())]
