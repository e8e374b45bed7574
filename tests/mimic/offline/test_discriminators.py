"""MILO's cost functions: RFF approximates the RBF kernel, the closed-form MMD witness, the
neural discriminator, the (s, s') features, the combined cost."""

import numpy as np
import pytest

from mimic.offline.discriminators import (
    NeuralCost,
    RandomFourierFeatures,
    RFFCost,
    TransitionFeatures,
    mmd_objective,
    rbf_kernel,
)
from mimic.offline.milo import milo_cost


def test_random_fourier_features_approximate_the_rbf_kernel():
    g = np.random.default_rng(0)
    x, y = g.standard_normal((40, 6)), g.standard_normal((30, 6))
    phi = RandomFourierFeatures(6, 20_000, bandwidth=2.0, seed=1)
    approx = phi(x) @ phi(y).T
    exact = rbf_kernel(x, y, 2.0)
    assert np.abs(approx - exact).max() < 0.05
    assert np.abs(approx - exact).mean() < 0.01
    assert np.abs(approx - exact).max() < 0.5 * np.abs(exact - exact.mean()).max()


def test_the_witness_is_the_closed_form_maximiser_of_eq_4_4():
    g = np.random.default_rng(1)
    expert = g.standard_normal((500, 3))
    policy = g.standard_normal((400, 3)) + np.array([1.0, 0.0, 0.0])
    cost = RFFCost(expert, features=512, bandwidth=1.5, seed=0)
    stats = cost.update(policy)
    pe, pp = cost.phi(expert), cost.phi(policy)
    np.testing.assert_allclose(cost.w, pp.mean(0) - pe.mean(0))
    best = mmd_objective(cost.w, pp, pe)
    for _ in range(20):  # concave objective: every other w is worse
        other = cost.w + 0.05 * g.standard_normal(cost.w.shape)
        assert mmd_objective(other, pp, pe) < best
    # ‖w*‖² is the (biased) MMD² estimate of the RFF kernel, close to the exact kernel's
    k = lambda a, b: rbf_kernel(a, b, 1.5).mean()  # noqa: E731
    mmd2 = k(policy, policy) + k(expert, expert) - 2 * k(policy, expert)
    assert stats["mmd2"] == pytest.approx(mmd2, rel=0.15)
    assert cost(policy).mean() > cost(expert).mean()  # f is high where the policy is


def test_median_bandwidth_is_used_when_none_is_given():
    g = np.random.default_rng(2)
    x = g.standard_normal((200, 4)) * 3
    cost = RFFCost(x, features=64, bandwidth=None, seed=0)
    d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))[np.triu_indices(200, 1)]
    assert cost.bandwidth == pytest.approx(np.median(d))


def test_neural_discriminator_costs_the_policy_more_than_the_expert():
    g = np.random.default_rng(3)
    expert = g.standard_normal((600, 4))
    policy = g.standard_normal((600, 4)) + 1.5
    cost = NeuralCost(expert, [32, 32], 3e-3, steps=200, batch_size=128, grad_penalty=0.1,
                      seed=0)  # fmt: skip
    stats = cost.update(policy)
    assert stats["disc_accuracy"] > 0.8
    assert cost(policy).mean() > 2 * cost(expert).mean()
    assert (cost(expert) >= 0).all()


def test_transition_features_normalise_both_states_alike():
    expert = np.array([[0.0, 10.0], [2.0, 30.0]], dtype=np.float32)
    feats = TransitionFeatures(expert)
    x = feats(expert, expert[::-1])
    np.testing.assert_allclose(x, [[-1, -1, 1, 1], [1, 1, -1, -1]])  # by the given states


def test_cost_mixes_discriminator_and_bonus_by_lambda():
    f, b = np.array([1.0, 2.0]), np.array([10.0, 0.0])
    np.testing.assert_allclose(milo_cost(f, b, 0.0), f)
    np.testing.assert_allclose(milo_cost(f, b, 1.0), b)
    np.testing.assert_allclose(milo_cost(f, b, 0.25), [0.75 + 2.5, 1.5])
