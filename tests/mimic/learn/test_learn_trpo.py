import torch
from torch.distributions import kl_divergence

from mimic.learn.config import TRPOConfig
from mimic.learn.networks import GaussianPolicy, ValueFunction
from mimic.learn.trpo import TRPO, conjugate_gradient


def test_conjugate_gradient_solves_a_known_spd_system():
    g = torch.Generator().manual_seed(0)
    m = torch.randn(6, 6, generator=g, dtype=torch.float64)
    a = m @ m.T + 0.5 * torch.eye(6, dtype=torch.float64)
    x_true = torch.randn(6, generator=g, dtype=torch.float64)
    b = a @ x_true
    x = conjugate_gradient(lambda v: a @ v, b, iters=6)  # exact in n steps for n×n
    torch.testing.assert_close(x, x_true, rtol=1e-8, atol=1e-8)
    few = conjugate_gradient(lambda v: a @ v, b, iters=2)
    assert torch.linalg.norm(a @ few - b) > 1e-6  # fewer steps: only approximate


def _setup(name: str, max_kl: float):
    torch.manual_seed(1)
    policy = GaussianPolicy(5, 2, [32], "tanh", init_std=0.5, learn_std=True, init_output_scale=0.5)
    value = ValueFunction(5, [8], "tanh", policy.obs_norm)
    trpo = TRPO(policy, value, TRPOConfig(name=name, max_kl=max_kl, cg_damping=0.0, cg_iters=50))
    g = torch.Generator().manual_seed(2)
    obs = torch.randn(512, 5, generator=g)
    with torch.no_grad():
        actions = policy.distribution(obs).sample()
    adv = torch.randn(512, generator=g) + actions[:, 0]  # a direction worth stepping in
    return policy, trpo, obs, actions, adv


def _kl(policy, before, obs):
    with torch.no_grad():
        return kl_divergence(before, policy.distribution(obs)).sum(-1).mean().item()


def test_trpo_step_respects_the_kl_bound_and_improves_the_surrogate():
    policy, trpo, obs, actions, adv = _setup("trpo", 0.01)
    with torch.no_grad():
        d = policy.distribution(obs)
        before = torch.distributions.Normal(d.mean.clone(), d.stddev.clone())
    stats = trpo.policy_step(obs, actions, adv)
    assert stats["step_accepted"] == 1.0
    kl = _kl(policy, before, obs)
    assert 0 < kl <= 0.01
    assert stats["kl"] == kl
    assert stats["surrogate_gain"] > 0


def test_npg_step_lands_on_the_quadratic_trust_region_boundary():
    # for a small δ the KL is ≈ ½ Δθᵀ F Δθ = δ at the natural step's length
    policy, trpo, obs, actions, adv = _setup("npg", 1e-4)
    with torch.no_grad():
        d = policy.distribution(obs)
        before = torch.distributions.Normal(d.mean.clone(), d.stddev.clone())
    trpo.policy_step(obs, actions, adv)
    assert abs(_kl(policy, before, obs) - 1e-4) < 2e-5
