"""PPO's adaptive step size and value-target scale (mimic/learn/ppo.py, critic.py)."""

import pytest
import torch

from mimic.learn.config import PPOConfig
from mimic.learn.critic import fit_critic
from mimic.learn.networks import GaussianPolicy, ValueFunction
from mimic.learn.ppo import KL_LR_FACTOR, KL_LR_RANGE, PPO


def _ppo(**cfg) -> PPO:
    torch.manual_seed(0)
    policy = GaussianPolicy(3, 2, [16], "tanh", 0.1, False)
    value = ValueFunction(3, [16], "tanh", policy.obs_norm)
    return PPO(policy, value, PPOConfig(**cfg))


@pytest.mark.parametrize(
    "kl, factor", [(1.0, 1 / KL_LR_FACTOR), (0.001, KL_LR_FACTOR), (0.01, 1.0)]
)
def test_step_size_follows_the_kl(kl, factor):
    ppo = _ppo(actor_lr=1e-4, kl_target=0.01)
    assert ppo._adapt_step_size(kl) == pytest.approx(1e-4 * factor)
    assert ppo.actor_opt.param_groups[0]["lr"] == pytest.approx(1e-4 * factor)


def test_step_size_stays_in_its_range_and_is_checkpointed():
    ppo = _ppo(actor_lr=1e-4, kl_target=0.01)
    for _ in range(100):
        lr = ppo._adapt_step_size(10.0)
    assert lr == pytest.approx(1e-4 / KL_LR_RANGE)
    again = _ppo(actor_lr=1e-4, kl_target=0.01)
    again.load_optimiser_states(ppo.optimiser_states())
    assert again.actor_opt.param_groups[0]["lr"] == pytest.approx(lr)


def test_value_scale_makes_the_network_learn_the_scaled_target():
    torch.manual_seed(0)
    value = ValueFunction(3, [32], "tanh", GaussianPolicy(3, 2, [4], "tanh", 0.1, False).obs_norm)
    obs = torch.randn(256, 3)
    targets = torch.full((256,), 20.0)
    opt = torch.optim.Adam(value.net.parameters(), lr=1e-2)
    gen = torch.Generator().manual_seed(0)
    fit_critic(value, opt, obs, targets, 200, 256, 0.0, gen, value_scale=20.0)
    with torch.no_grad():
        raw = value(obs).numpy()
    assert abs(raw.mean() - 1.0) < 0.1  # the network holds V / c, not V = 20


def test_evaluation_runs_training_only_settings_at_the_env_defaults():
    from mimic.learn.config import TrainConfig

    cfg = TrainConfig.model_validate(
        {
            "env": {
                "id": "mimic/HumanoidImitate-v0",
                "kwargs": {
                    "motion": "walk",
                    "horizon": 10.0,
                    "pose_termination": 0.25,
                    "reset_options": {"state_noise": 0.01},
                },
            },
            "algo": {"name": "ppo"},
        }
    )
    ev = cfg.env.kwargs.for_evaluation()
    assert (ev.horizon, ev.pose_termination) == (20.0, None)
    assert ev.motion == "walk" and ev.reset_options == cfg.env.kwargs.reset_options
    assert cfg.env.kwargs.horizon == 10.0  # the training options are left as they were
