"""Task files: the examples load, a round trip keeps the task, every defect names its key."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmptamp.errors import InputError
from dmptamp.symbolic import TaskFileError, load_task_file, random_task, task_file_text

EXAMPLES = sorted((Path(__file__).parents[2] / "examples" / "tasks").glob("*.toml"))

BASE = """\
name = "t"
[grid]
rows = 2
cols = 2
[start]
"0,0" = "a"
"0,1" = "b"
[goal]
"1,1" = "a"
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "task.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_load(path: Path) -> None:
    tf = load_task_file(path)
    assert tf.task.cubes and tf.path == path


def test_optional_fields(tmp_path: Path) -> None:
    tf = load_task_file(_write(tmp_path, BASE))
    assert tf.seed is None and tf.pitch_x is None and tf.cube_size is None
    assert tf.task.start == {"a": (0, 0), "b": (0, 1)} and tf.task.goal == {"a": (1, 1)}
    text = BASE.replace('name = "t"', 'name = "t"\nseed = 4').replace(
        "cols = 2", "cols = 2\npitch_x = 0.1\npitch_y = 0.15\n[cubes]\nsize = 0.03\nheight = 0.05"
    )
    tf = load_task_file(_write(tmp_path, text))
    assert (tf.seed, tf.pitch_x, tf.pitch_y, tf.cube_size, tf.cube_height) == (
        4,
        0.1,
        0.15,
        0.03,
        0.05,
    )


def test_round_trip(tmp_path: Path) -> None:
    task = random_task(np.random.default_rng(8), n_rows=3, n_cols=4, n_cubes=7, name="rt")
    tf = load_task_file(_write(tmp_path, task_file_text(task, seed=3)))
    assert tf.task == task and tf.seed == 3


@pytest.mark.parametrize(
    ("edit", "pattern"),
    [
        (('"0,1" = "b"', '"0,1" = "a"'), r'start\."0,1" \(line 7\): cube a is in two cells'),
        (('"1,1" = "a"', '"1,1" = "z"'), r'goal\."1,1" \(line 9\): unknown cube'),
        (('"1,1" = "a"', '"2,1" = "a"'), r'goal\."2,1" \(line 9\): unknown cell \(2, 1\)'),
        (('"1,1" = "a"', '"x" = "a"'), r"goal.x \(line 9\): unknown cell"),
        (('"1,1" = "a"', '"1,1" = ["a", "b"]'), "two cubes in one cell"),
        (('"1,1" = "a"', '"1,1" = "a"\n"1, 1" = "b"'), "given twice"),
        (('"1,1" = "a"', '"1,1" = "a"\n"1,1" = "b"'), r"not valid TOML.*line 10"),
        (('"1,1" = "a"', '"1,1" = ""\n"1,0" = ""\n"0,0" = ""'), "leaves a cube nowhere"),
        (("cols = 2", "cols = 2\ncolour = 1"), r"grid.colour \(line 5\): unknown key"),
        (("rows = 2", "rows = 0"), "grid.rows.*positive integer"),
        (
            ("[start]", '[cubes]\nnames = ["a", "b", "c", "d", "e"]\n[start]'),
            "more cubes than cells",
        ),
        (("[start]", '[cubes]\nnames = ["a", "b", "c"]\n[start]'), "no start cell for cube"),
        (('name = "t"', "seed = -1"), "seed.*non-negative"),
    ],
)
def test_defects_name_the_key(tmp_path: Path, edit: tuple[str, str], pattern: str) -> None:
    text = BASE.replace(*edit)
    assert text != BASE
    with pytest.raises(TaskFileError, match=pattern):
        load_task_file(_write(tmp_path, text))


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_task_file(tmp_path / "nope.toml")


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=200))
def test_any_text_loads_or_fails_cleanly(text: str) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "t.toml"
        path.write_text(BASE + text, encoding="utf-8")
        try:
            load_task_file(path)
        except TaskFileError:
            pass
