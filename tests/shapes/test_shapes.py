"""Checkpoint geometry, shape measures, the PI² cost and the shape library."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmptamp.dmp import DMP, minimum_jerk_demo
from dmptamp.errors import ConfigError, InputError, ShapeError
from dmptamp.improve import PI2Config
from dmptamp.shapes import (
    IndependentConfig,
    LibraryConfig,
    RunStatus,
    ShapeInputError,
    build_library,
    checkpoint_boundaries,
    checkpoint_fractions,
    measure_shape,
    measure_steepness,
    rl_from_boundaries,
    run_to_targets,
    sample_independent,
    shape_cost,
)

RLS = [k / 10 for k in range(1, 11)]


@pytest.mark.parametrize("rl", RLS)
def test_checkpoints_round_trip(rl: float) -> None:
    b1, b2 = checkpoint_boundaries(rl)
    assert 1 <= b1 < b2 <= 20
    assert b1 + b2 == 21  # symmetric about the centre
    assert rl_from_boundaries(b1, b2) == pytest.approx(rl)


def test_checkpoint_examples() -> None:
    assert checkpoint_boundaries(0.1) == (10, 11)
    assert checkpoint_boundaries(1.0) == (1, 20)
    assert checkpoint_fractions(0.5) == pytest.approx((6 / 21, 15 / 21))
    assert checkpoint_fractions(0.15, exact=False) == pytest.approx((9.5 / 21, 11.5 / 21))


@pytest.mark.parametrize("rl", [0.0, 0.15, 1.1, -0.3])
def test_invalid_rl(rl: float) -> None:
    with pytest.raises(ShapeInputError, match=r"0\.1, 0\.2"):
        checkpoint_boundaries(rl)


def _trapezoid(start: np.ndarray, goal: np.ndarray, height: float, n: int = 400) -> np.ndarray:
    """Up at 5 % of the path, flat, down at 95 %: heights at all inner checkpoints = height."""
    s = np.linspace(0, 1, n)
    ys = start + s[:, None] * (goal - start)
    lift = np.clip(np.minimum(s, 1 - s) / 0.04, 0, 1) * height
    ys[:, 2] += lift
    return ys


def test_measure_shape_of_a_trapezoid() -> None:
    start, goal = np.array([0.3, 0.1, 0.02]), np.array([0.3, 0.5, 0.02])
    ys = _trapezoid(start, goal, 0.08)
    m = measure_shape(ys, start, goal, 0.5, rc_requested=0.25)
    assert m.length == pytest.approx(0.4)
    assert m.rc == pytest.approx(0.2)
    assert m.d_h == pytest.approx(0.05)
    assert m.d_g == pytest.approx(0.0, abs=1e-12)


def test_height_over_a_tilted_start_goal_line() -> None:
    start, goal = np.array([0.0, 0.0, 0.30]), np.array([0.2, 0.0, 0.05])
    ys = _trapezoid(start, goal, 0.04)
    m = measure_shape(ys, start, goal, 0.3)
    assert m.rc == pytest.approx(0.2, abs=1e-3)  # measured over the line, not over z0 or g_z


def test_measure_shape_errors() -> None:
    ys = np.zeros((10, 3))
    with pytest.raises(ShapeInputError, match="differ horizontally"):
        measure_shape(ys, np.zeros(3), np.array([0, 0, 0.3]), 0.5)
    with pytest.raises(InputError, match="shape"):
        measure_shape(np.zeros((10, 2)), np.zeros(3), np.ones(3), 0.5)


@settings(max_examples=50, deadline=None)
@given(
    angle=st.floats(-np.pi, np.pi),
    length=st.floats(0.02, 1.0),
    height=st.floats(0.0, 0.5),
    rl=st.sampled_from(RLS),
)
def test_measure_shape_is_rotation_and_scale_invariant(
    angle: float, length: float, height: float, rl: float
) -> None:
    start = np.array([0.1, -0.2, 0.05])
    goal = start + length * np.array([np.cos(angle), np.sin(angle), 0.0])
    m = measure_shape(_trapezoid(start, goal, height * length), start, goal, rl)
    assert np.isfinite(m.rc) and m.rc == pytest.approx(height, abs=1e-9)


def test_cost_terms() -> None:
    n = 50
    length = 0.15
    xs = np.linspace(0, length, n)[None].repeat(2, axis=0)
    zs = np.zeros((2, n))
    zs[1] = 0.05 * np.sin(np.linspace(0, np.pi, n))
    terms = shape_cost(xs, zs, 0.0, length, np.array([0.06, 0.09]))
    assert terms.scope == pytest.approx([0.0, 0.0])
    assert terms.goal_error == pytest.approx([0.0, 0.0])
    assert terms.cost[1] < terms.cost[0]  # higher is cheaper
    over = xs.copy()
    over[0, -5:] = length + 0.01  # beyond the goal by more than the margin
    assert shape_cost(over, zs, 0.0, length, np.array([0.06, 0.09])).scope[0] > 0


def test_library_config_validation() -> None:
    with pytest.raises(ConfigError, match=r"0\.1, 0\.2"):
        LibraryConfig(rl_values=(0.15,)).validate()
    with pytest.raises(ConfigError, match="duplicates"):
        LibraryConfig(rl_values=(0.3, 0.3)).validate()


def test_small_library_converges_and_is_reproducible() -> None:
    dmp = DMP()
    lib_cfg = LibraryConfig(rl_values=(0.3, 0.9), target_height=0.045)
    a = build_library(dmp, PI2Config(), lib_cfg, np.random.default_rng(5))
    b = build_library(dmp, PI2Config(), lib_cfg, np.random.default_rng(5))
    assert [r.status for r in a.runs] == [RunStatus.CONVERGED] * 2
    ds = a.dataset
    assert ds.n_samples == sum(r.n_updates for r in a.runs)
    assert np.array_equal(ds.weights, b.dataset.weights)
    for i, run in enumerate(a.runs):
        mask = ds.run == i
        assert np.array_equal(ds.update[mask], np.arange(1, run.n_updates + 1))
        assert run.final_rc * dmp.config.demo_length > 0.045
        assert run.final_goal_error < 1e-3
    assert set(np.unique(ds.rl)) == {0.3, 0.9}


def test_update_cap_is_reported() -> None:
    lib = build_library(
        DMP(),
        PI2Config(max_updates=5),
        LibraryConfig(rl_values=(0.5,)),
        np.random.default_rng(0),
    )
    assert lib.runs[0].status is RunStatus.MAX_UPDATES
    assert lib.runs[0].n_updates == 5


def test_cost_fast_path_equals_general_path() -> None:
    rng = np.random.default_rng(2)
    xs = np.sort(rng.uniform(-0.01, 0.16, (6, 200)), axis=1)
    zs = rng.uniform(0, 0.1, (6, 200))
    cps = np.array([0.05, 0.1])
    fast = shape_cost(xs, zs, 0.001, 0.15, cps)
    general = shape_cost(xs[None], zs[None], 0.001, 0.15, cps[None, None])
    for name in ("cost", "height", "goal_error", "scope"):
        np.testing.assert_allclose(getattr(fast, name), getattr(general, name)[0], atol=1e-15)
    # scope = −Σ min(0, m + x) − Σ min(0, m + l − x)
    ref = -np.minimum(0, 0.001 + xs).sum(1) - np.minimum(0, 0.001 + 0.15 - xs).sum(1)
    np.testing.assert_allclose(fast.scope, ref, atol=1e-15)


def test_lockstep_runs_equal_solo_runs() -> None:
    dmp = DMP()
    lib_cfg = LibraryConfig(rl_values=(0.2, 0.6, 1.0), target_height=0.06)
    solo = build_library(dmp, PI2Config(), lib_cfg, np.random.default_rng(9), lockstep=False)
    together = build_library(dmp, PI2Config(), lib_cfg, np.random.default_rng(9), lockstep=True)
    assert [r.n_updates for r in solo.runs] == [r.n_updates for r in together.runs]
    assert len({r.n_updates for r in solo.runs}) > 1  # runs stop at different updates
    # the same updates; the weights to rounding (numpy's batched and single products may sum
    # in different orders, which numpy 2.4 does on this machine)
    np.testing.assert_allclose(solo.dataset.weights, together.dataset.weights, rtol=0, atol=1e-12)
    np.testing.assert_allclose(solo.dataset.rc, together.dataset.rc, rtol=0, atol=1e-12)


def test_rc_between_sees_a_dip_between_the_checkpoints() -> None:
    start, goal = np.zeros(3), np.array([0.21, 0.0, 0.0])
    ys = _trapezoid(start, goal, 0.05)
    assert measure_shape(ys, start, goal, 0.5).rc_between == pytest.approx(0.05 / 0.21)
    s = np.linspace(0, 1, ys.shape[0])
    ys[:, 2] -= 0.04 * np.exp(-(((s - 0.5) / 0.05) ** 2))  # a sag in the middle
    m = measure_shape(ys, start, goal, 0.5)
    assert m.rc == pytest.approx(0.05 / 0.21, abs=1e-3)  # the checkpoints do not see it
    assert m.rc_between == pytest.approx(0.01 / 0.21, abs=1e-3)


def test_lockstep_cost_with_scratch_equals_general_path() -> None:
    """The lock-step path (one checkpoint pair per run), with and without a reused work array."""
    rng = np.random.default_rng(4)
    xs = rng.uniform(-0.01, 0.16, (3, 5, 200))  # not sorted: the nearest step is any step
    zs = rng.uniform(0, 0.1, (3, 5, 200))
    cps = np.array([[0.05, 0.1], [0.07, 0.08], [0.01, 0.14]])
    general = shape_cost(xs, zs, 0.001, 0.15, cps[:, None, :])
    scratch = np.full((3, 5, 2, 200), np.nan)
    for work in (None, scratch, scratch):  # reused twice: stale contents must not matter
        lock = shape_cost(xs, zs, 0.001, 0.15, cps, scratch=work)
        for name in ("cost", "height", "goal_error", "scope"):
            assert np.array_equal(getattr(lock, name), getattr(general, name))


def _tent(start: np.ndarray, goal: np.ndarray, peak: float, n: int = 2101) -> np.ndarray:
    """A tent over the start → goal line, vertices on samples: h(u) = peak (1 − |2u/l − 1|)."""
    s = np.linspace(0, 1, n)
    ys = start + s[:, None] * (goal - start)
    ys[:, 2] += peak * (1 - np.abs(2 * s - 1))
    return ys


def test_measure_steepness_of_a_tent() -> None:
    """h(p₁(r)) = P (22 − 20 r)/21 on a tent of peak P, so r̂_L = (22 − 21 r_c l / P)/20."""
    start, goal = np.array([0.2, 0.1, 0.0]), np.array([0.2, 0.3, 0.0])
    ys = _tent(start, goal, 0.1)
    for rc in (0.3, 0.4, 0.45):
        expected = (22 - 21 * rc * 0.2 / 0.1) / 20
        assert measure_steepness(ys, start, goal, rc) == pytest.approx(expected, abs=1e-9)
    assert measure_steepness(ys, start, goal, 0.6) == pytest.approx(0.05)  # above the peak
    assert measure_steepness(ys, start, goal, 0.01) == 1.0  # clears even the widest region
    # a trapezoid at height H clears every region at r_c = H / l
    box = _trapezoid(start, goal, 0.08)
    assert measure_steepness(box, start, goal, 0.39) == 1.0


def test_measure_steepness_errors() -> None:
    with pytest.raises(ShapeInputError, match="shape"):
        measure_steepness(np.zeros((10, 2)), np.zeros(3), np.ones(3), 0.5)


def test_measure_shape_continuous_checkpoints() -> None:
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0])
    ys = _tent(start, goal, 0.1)
    m = measure_shape(ys, start, goal, 0.35, exact=False)
    assert m.rc == pytest.approx(0.1 * (22 - 20 * 0.35) / 21 / 0.2, abs=1e-3)
    with pytest.raises(ShapeInputError):
        measure_shape(ys, start, goal, 0.35)


def _target_runs(pool: int, n: int = 9, cost: str = "auto"):  # type: ignore[no-untyped-def]
    dmp = DMP()
    demo = dmp.fit(minimum_jerk_demo(dmp.config))
    rng = np.random.default_rng(5)
    rls, rcs = rng.uniform(0.1, 1.0, n), rng.uniform(0.05, 0.25, n)
    return run_to_targets(
        dmp, demo, rls, rcs, PI2Config(), LibraryConfig(), rng.spawn(n), pool=pool, cost=cost
    )


def test_target_runs_meet_their_targets_whatever_the_pool() -> None:
    runs = _target_runs(pool=4)
    assert runs.converged.all()
    assert (runs.rc > runs.rc_target).all() and (runs.goal_error < 1e-3).all()
    # the recorded r_c is the continuous-checkpoint measure of the recorded weights
    dmp = DMP()
    demo = dmp.fit(minimum_jerk_demo(dmp.config))
    start, goal = np.zeros(3), np.array([0.15, 0.0, 0.0])
    for i in range(runs.n_runs):
        w = np.stack([runs.weights[i, :10], demo[1], runs.weights[i, 10:]])
        m = measure_shape(dmp.rollout(start, goal, w).ys, start, goal, runs.rl[i], exact=False)
        assert m.rc == pytest.approx(runs.rc[i], abs=1e-12)
    # a run's result does not depend on the pool it shares (sizes 1, 4, all)
    for pool in (1, 9):
        other = _target_runs(pool=pool)
        np.testing.assert_array_equal(other.n_updates, runs.n_updates)
        np.testing.assert_allclose(other.weights, runs.weights, rtol=0, atol=1e-12)
    ds = runs.to_dataset()
    assert ds.n_samples == 9 and ds.run.tolist() == list(range(9))
    # the compiled cost (used from 100 runs on) walks the same runs
    compiled = _target_runs(pool=4, cost="compiled")
    np.testing.assert_array_equal(compiled.n_updates, runs.n_updates)
    np.testing.assert_allclose(compiled.weights, runs.weights, rtol=0, atol=1e-9)


def test_sample_independent_is_seeded_and_in_range() -> None:
    dmp = DMP()
    demo = dmp.fit(minimum_jerk_demo(dmp.config))
    cfg = IndependentConfig(n_samples=6, rc_range=(0.05, 0.2), rl_range=(0.3, 0.6))

    def draw(seed: int):  # type: ignore[no-untyped-def]
        return sample_independent(
            dmp, demo, PI2Config(), LibraryConfig(), cfg, np.random.default_rng(seed)
        )

    a, b, c = draw(1), draw(1), draw(2)
    np.testing.assert_array_equal(a.weights, b.weights)
    assert not np.array_equal(a.rl, c.rl)
    assert (a.rl >= 0.3).all() and (a.rl <= 0.6).all()
    assert (a.rc_target >= 0.05).all() and (a.rc_target <= 0.2).all()


def test_independent_config_validation() -> None:
    for bad in (
        {"n_samples": 1},
        {"rl_range": (0.05, 0.5)},
        {"rl_range": (0.6, 0.5)},
        {"rc_range": (0.0, 1.0)},
        {"pool": 0},
    ):
        with pytest.raises(ConfigError):
            IndependentConfig(**bad).validate()  # type: ignore[arg-type]


def test_run_to_targets_input_errors() -> None:
    dmp = DMP()
    demo = dmp.fit(minimum_jerk_demo(dmp.config))
    rng = np.random.default_rng(0)
    with pytest.raises(ShapeError, match="one r_L, one r_c target and one generator"):
        run_to_targets(
            dmp,
            demo,
            np.array([0.5]),
            np.array([0.2, 0.3]),
            PI2Config(),
            LibraryConfig(),
            rng.spawn(1),
        )
    with pytest.raises(ShapeError, match="must be > 0"):
        run_to_targets(
            dmp,
            demo,
            np.array([0.5]),
            np.array([0.0]),
            PI2Config(),
            LibraryConfig(),
            rng.spawn(1),
        )


def test_compiled_pool_cost_equals_shape_cost() -> None:
    from dmptamp.shapes.compiled_cost import PoolCost

    dmp = DMP()
    lm = dmp.linear_map
    rng = np.random.default_rng(4)
    theta = rng.normal(scale=3.0, size=(6, 11, 20))
    theta[..., :10] += dmp.fit(minimum_jerk_demo(dmp.config))[0]
    cps = np.sort(rng.uniform(0.01, 0.14, (6, 2)), axis=1)
    x_base = lm.b_y * 0.15
    cost_of = PoolCost(lm.g_y, x_base, 0.002, 0.15, 10.0, 0.001, max_rows=100)
    cost, height, goal = cost_of(theta, cps)
    xs = x_base + theta[..., :10] @ lm.g_y.T
    zs = theta[..., 10:] @ lm.g_y.T
    ref = shape_cost(xs, zs, 0.002, 0.15, cps, 10.0, 0.001)
    assert (ref.scope > 0).any()  # the scope term is exercised
    np.testing.assert_allclose(height, ref.height, rtol=0, atol=1e-14)
    np.testing.assert_allclose(goal, ref.goal_error, rtol=0, atol=1e-14)
    np.testing.assert_allclose(cost, ref.cost, rtol=0, atol=1e-13)
