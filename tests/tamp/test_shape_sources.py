"""Shape sources: registered by name, each changing only the weights, the same tasks for all."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmptamp.bench.ablation import ablation_config, run_ablation, write_ablation
from dmptamp.errors import ConfigError
from dmptamp.tamp import (
    SHAPE_SOURCES,
    DmpTampSolver,
    ShapeSourceError,
    make_shape_source,
)
from dmptamp.tamp.config import ExecutiveConfig, TampConfig
from dmptamp.tamp.shapes import ShapeCandidate

START = np.array([0.35, -0.15, 0.02])
GOAL = np.array([0.55, 0.15, 0.02])
LOCAL = [s for s in SHAPE_SOURCES if s != "independent"]  # independent trains its own policy


def _first(source: Any, rc: float, rl: float) -> tuple[ShapeCandidate, np.ndarray]:
    shape, theta = next(
        source.candidates(rc, rl, start=START, goal=GOAL, corridor=None, rc_step=0.1, n_rc_steps=4)
    )
    return shape, theta


@pytest.mark.parametrize("name", LOCAL)
def test_every_source_gives_weights_for_the_request_first(
    policy: Any, policy_dir: Path, name: str
) -> None:
    source = make_shape_source(name, policy, policy_dir=policy_dir)
    lo, _ = policy.rc_range
    shape, theta = _first(source, lo + 0.2, 0.5)
    assert shape.inputs == (lo + 0.2, 0.5)
    assert shape.source == ("policy" if name == "qp" else name)  # no corridor: no QP shape
    assert theta.shape == (2 * policy.n_basis,) and np.isfinite(theta).all()


def test_the_sources_differ_where_they_should(policy: Any, policy_dir: Path) -> None:
    lo, hi = policy.rc_range
    rc = lo + 0.3 * (hi - lo)
    of = {n: make_shape_source(n, policy, policy_dir=policy_dir) for n in LOCAL}
    w = {n: _first(s, rc, 0.3)[1] for n, s in of.items()}
    assert np.array_equal(w["policy"], policy.predict(rc, 0.3))
    assert np.array_equal(w["network"], policy.predict_network(rc, 0.3))
    assert not np.allclose(w["policy"], w["network"])
    # a template is one vector for every request, then the correction
    fixed = policy.predict_network(0.5 if lo <= 0.5 <= hi else lo, 0.5)
    assert np.allclose(w["template"], policy.correct(fixed, rc, 0.3, any_scale=True))
    assert not np.allclose(w["template"], w["template-rl"])
    # the library's sample is one of the PI² samples, at the requested r_L
    from dmptamp.policy.training import read_dataset

    data = read_dataset(policy_dir)
    rows = np.flatnonzero(np.all(np.isclose(data.weights, w["library"]), axis=1))
    assert rows.size >= 1 and np.isclose(data.rl[rows[0]], 0.3)


def test_unknown_sources_are_refused_with_the_valid_names(policy: Any) -> None:
    with pytest.raises(ShapeSourceError, match="valid: policy, network"):
        make_shape_source("learned", policy)
    with pytest.raises(ConfigError, match=r"executive\.shapes 'x'"):
        ExecutiveConfig(shapes="x").validate()


def test_an_ablation_runs_every_source_on_the_same_tasks(
    policy: Any, policy_dir: Path, tmp_path: Path
) -> None:
    config = TampConfig()
    solvers = [
        (
            name,
            DmpTampSolver(
                policy,
                config=ablation_config(config, name),
                shapes=make_shape_source(name, policy, policy_dir=policy_dir),
            ),
        )
        for name in ("policy", "qp")
    ]
    ablation = run_ablation("mixed", 1, 3, solvers)
    plans = [tuple(t.result.plan) for r in ablation.results for t in r.tasks]
    assert plans[0] == plans[1]  # the same task, the same plan
    for row in ablation.rows:
        assert row.tasks_succeeded == row.tasks == 1
        assert row.first_attempt_success == row.actions == len(plans[0])
    qp = ablation.rows[1]
    assert qp.own_shapes is not None and qp.own_shapes > 0.9  # the QP's own shapes ran
    write_ablation(ablation, tmp_path)
    import json

    data = json.loads((tmp_path / "ablation.json").read_text())
    assert [r["shapes"] for r in data["rows"]] == ["policy", "qp"]
    for key in ("tasks_succeeded", "actions", "first_attempt_success", "shape_fallbacks"):
        assert all(isinstance(r[key], int) for r in data["rows"])
    for key in ("robot_time_s", "tcp_path_length_m", "peak_height_m", "min_clearance_m"):
        assert all(r[key]["median"] is not None for r in data["rows"])
    assert (tmp_path / "ablation.png").stat().st_size > 0
    assert (tmp_path / "qp" / "results.json").exists()


def test_continuous_steepness_needs_a_policy_that_accepts_it(policy: Any) -> None:
    from dmptamp.errors import InputError
    from dmptamp.tamp.config import EncoderConfig

    assert not policy.continuous_rl
    config = TampConfig(encoder=EncoderConfig(continuous_rl=True))
    with pytest.raises(InputError, match=r"policy\.continuous_rl=true"):
        DmpTampSolver(policy, config=config)


def test_a_template_reaches_any_requested_height(policy: Any) -> None:
    """The template's height is scaled by any ratio: far from its own r_c it still has the r_c
    asked for (the policy's moderate-only scaling would leave it at the template's). Heights
    near zero are not scaled (a ratio to nothing), so the low end is r_c = 0.1."""
    from dmptamp.shapes import measure_shape

    source = make_shape_source("template", policy)
    lo, hi = policy.rc_range
    start, goal = np.array([0.4, -0.1, 0.02]), np.array([0.6, 0.1, 0.02])
    for rc in (max(lo + 0.01, 0.1), hi - 0.01):
        theta = source.weights(ShapeCandidate(rc, 0.5))
        ys = policy.rollout_positions(rc, 0.5, start, goal, theta=theta)
        assert abs(measure_shape(ys, start, goal, 0.5).rc - rc) < 0.01
