"""Reading cube-world PDDL written elsewhere back into cells, cubes and tasks."""

from pathlib import Path

import numpy as np

from dmptamp.symbolic import cube_world_view, random_task, read_pddl
from dmptamp.symbolic.pddl import DOMAIN_PDDL, problem_pddl

PDDL = Path(__file__).parents[2] / "examples" / "pddl"


def test_written_problem_reads_back_to_the_same_task() -> None:
    task = random_task(np.random.default_rng(12), n_rows=2, n_cols=4, n_cubes=6, name="rb")
    view = cube_world_view(read_pddl(DOMAIN_PDDL, problem_pddl(task)))
    assert view is not None
    assert view.to_task() == task


def test_free_names_are_kept() -> None:
    problem = read_pddl(
        (PDDL / "cube_world_untyped.pddl").read_text(), (PDDL / "kitchen_shelf.pddl").read_text()
    )
    view = cube_world_view(problem)
    assert view is not None
    assert view.cells == ("shelf-left", "shelf-right", "counter", "sink")
    assert view.start == {"mug": "shelf-left", "bowl": "shelf-right", "cup": "counter"}
    assert view.goal == {"bowl": "shelf-left", "mug": "shelf-right"}
    assert view.empty_goal_cells == ("sink",)
    assert view.to_task() is None  # not cell-R-C names: no grid


def test_other_domains_are_not_cube_worlds() -> None:
    problem = read_pddl(
        (PDDL / "blocksworld_domain.pddl").read_text(),
        (PDDL / "blocksworld_tower4.pddl").read_text(),
    )
    assert cube_world_view(problem) is None
