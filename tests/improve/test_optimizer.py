"""The episodic optimiser and its cost-to-weight rules (no DMP involved)."""

import numpy as np
import pytest

from dmptamp.errors import ConfigError, ImproveError, RegistryError
from dmptamp.improve import EpisodicOptimizer, PI2Config, cem_weights, get_weighting, pi2_weights


@pytest.mark.parametrize("seed", range(5))
def test_pi2_weights_are_a_monotone_distribution(seed: int) -> None:
    costs = np.random.default_rng(seed).normal(size=10)
    w = pi2_weights(costs, 10.0)
    assert np.all(w >= 0)
    assert w.sum() == pytest.approx(1.0)
    order = np.argsort(costs)
    assert np.all(np.diff(w[order]) <= 1e-15)  # lower cost, higher weight
    assert w[order[0]] / w[order[-1]] == pytest.approx(np.exp(10.0))


def test_pi2_weights_uniform_for_equal_costs() -> None:
    assert pi2_weights(np.full(7, 3.0), 10.0) == pytest.approx(np.full(7, 1 / 7))


def test_pi2_weights_batched() -> None:
    costs = np.array([[1.0, 2.0, 3.0], [5.0, 5.0, 5.0]])
    w = pi2_weights(costs, 10.0)
    assert w.sum(axis=1) == pytest.approx([1.0, 1.0])
    assert w[1] == pytest.approx([1 / 3] * 3)
    assert w[0] == pytest.approx(pi2_weights(costs[0], 10.0))


def test_cem_weights_pick_the_best_half() -> None:
    w = cem_weights(np.array([4.0, 1.0, 3.0, 2.0]), 10.0)
    assert w == pytest.approx([0.0, 0.5, 0.0, 0.5])


def test_unknown_weighting_lists_the_rules() -> None:
    with pytest.raises(RegistryError, match="cem, pi2"):
        get_weighting("cma")
    with pytest.raises(RegistryError):
        PI2Config(weighting="cma").validate()


@pytest.mark.parametrize("rule", ["pi2", "cem"])
def test_optimizer_minimises_a_quadratic(rule: str) -> None:
    target = np.linspace(-1, 1, 6)
    opt = EpisodicOptimizer(np.zeros(6), 0.1, n_samples=10, weighting=rule)
    rng = np.random.default_rng(0)
    for _ in range(400):
        samples = opt.ask(rng)
        opt.tell(samples, ((samples - target) ** 2).sum(axis=-1))
    assert np.linalg.norm(opt.mean - target) < 0.2 * np.linalg.norm(target)
    assert opt.n_updates == 400


def test_seeded_run_is_bit_reproducible() -> None:
    def run() -> np.ndarray:
        opt = EpisodicOptimizer(np.ones(4), 0.3)
        rng = np.random.default_rng(42)
        for _ in range(20):
            s = opt.ask(rng)
            opt.tell(s, np.abs(s).sum(axis=-1))
        return opt.mean

    assert np.array_equal(run(), run())


def test_ask_shapes_and_batch_mask() -> None:
    opt = EpisodicOptimizer(np.zeros((3, 5)), 0.1, n_samples=4)
    samples = opt.ask(np.random.default_rng(0))
    assert samples.shape == (3, 4, 5)
    before = opt.mean.copy()
    opt.tell(samples, samples.sum(axis=-1), active=np.array([True, False, True]))
    assert np.array_equal(opt.mean[1], before[1])
    assert not np.array_equal(opt.mean[0], before[0])


def test_covariance_decay() -> None:
    opt = EpisodicOptimizer(np.zeros(2), 1.0, covariance_decay=0.81)
    s = opt.ask(np.random.default_rng(0))
    opt.tell(s, s[..., 0])
    assert opt.sigma == pytest.approx([0.9, 0.9])


def test_no_decay_by_default_matches_thesis() -> None:
    cfg = PI2Config()
    assert (cfg.n_samples, cfg.sigma, cfg.eliteness, cfg.covariance_decay) == (10, 0.04, 10.0, 1.0)


def test_invalid_settings() -> None:
    with pytest.raises(ImproveError, match="sigma"):
        EpisodicOptimizer(np.zeros(2), -0.1)
    with pytest.raises(ImproveError, match="n_samples"):
        EpisodicOptimizer(np.zeros(2), 0.1, n_samples=1)
    with pytest.raises(ConfigError, match="sigma"):
        PI2Config(sigma=-0.04).validate()
    opt = EpisodicOptimizer(np.zeros(2), 0.1)
    with pytest.raises(ImproveError, match="shape"):
        opt.tell(opt.ask(np.random.default_rng(0)), np.zeros(3))


def test_one_generator_per_problem_reproduces_solo_problems() -> None:
    solo = [EpisodicOptimizer(np.full(3, float(i)), 0.2) for i in range(4)]
    batched = EpisodicOptimizer(np.arange(4.0)[:, None].repeat(3, axis=1), 0.2)
    gens_solo = [np.random.default_rng(i) for i in range(4)]
    gens_batch = [np.random.default_rng(i) for i in range(4)]
    for _ in range(5):
        samples = batched.ask(gens_batch)
        batched.tell(samples, (samples**2).sum(axis=-1))
        for opt, g in zip(solo, gens_solo, strict=True):
            s = opt.ask(g)
            opt.tell(s, (s**2).sum(axis=-1))
    assert np.array_equal(batched.mean, np.stack([o.mean for o in solo]))
    with pytest.raises(ImproveError, match="one per row"):
        batched.ask(gens_batch[:2])
