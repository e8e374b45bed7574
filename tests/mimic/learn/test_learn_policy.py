"""One policy module: the learner, rollout workers and loaded checkpoints build the same policy."""

import numpy as np
import torch

from mimic.jobs.rundir import RunDir
from mimic.learn.config import TrainConfig
from mimic.learn.policy import PolicySpec, load_policy, spec_for_run
from mimic.learn.train import Trainer, train

FLOOR = 0.5  # far above the default 0.02: InvertedPendulum's velocity components fall below it


def _cfg(workers: int) -> TrainConfig:
    return TrainConfig.model_validate(
        {
            "env": {"id": "InvertedPendulum-v5"},
            "algo": {"name": "ppo", "gamma": 0.99, "minibatch_size": 64, "actor_lr": 3e-4},
            "policy": {
                "hidden": [16],
                "value_hidden": [16],
                "init_std": 0.3,
                "init_output_scale": 1.0,
                "obs_norm_std_floor": FLOOR,
                "obs_norm_samples": 5000,
            },
            "rollout": {"samples_per_iter": 200, "num_envs": 2, "num_workers": workers},
            "iterations": 2,
            "eval_episodes": 1,
        }
    )


def test_normaliser_settings_travel_with_the_state_dict():
    spec, _ = spec_for_run(_cfg(0))
    policy = spec.build()
    assert float(policy.obs_norm.std_floor) == FLOOR
    assert float(policy.obs_norm.max_samples) == 5000
    default = PolicySpec.from_dict({**spec.to_dict(), "obs_norm_std_floor": 0.02}).build()
    default.load_state_dict(policy.state_dict())
    assert float(default.obs_norm.std_floor) == FLOOR


def test_an_old_state_dict_without_the_settings_loads_with_the_configured_ones():
    spec, _ = spec_for_run(_cfg(0))
    policy = spec.build()
    settings = ("std_floor", "max_samples")
    old = {k: v for k, v in policy.state_dict().items() if not k.endswith(settings)}
    fresh = spec.build()
    fresh.load_state_dict(old)
    assert float(fresh.obs_norm.std_floor) == FLOOR


def test_worker_and_learner_log_probabilities_agree(tmp_path):
    trainer = Trainer(_cfg(1), RunDir(tmp_path))
    try:
        trainer.step()  # the normaliser now has statistics, some std below the floor
        norm = trainer.policy.obs_norm
        assert ((norm.m2 / norm.count).sqrt() < FLOOR).any()
        batch = trainer.sampler.collect(trainer.actor, 1, rate=1.0)
        obs, actions = torch.as_tensor(batch.obs), torch.as_tensor(batch.actions)
        with torch.no_grad():
            learner = trainer.policy.log_prob(obs, actions).numpy()
            # what a policy with the default floor (the bug of issue 8) would have computed
            stale = trainer.spec.build()
            stale.load_state_dict(trainer.policy.state_dict())
            stale.obs_norm.std_floor.fill_(0.02)
            stale_lp = stale.log_prob(obs, actions).numpy()
        np.testing.assert_allclose(batch.log_probs, learner, rtol=0, atol=1e-4)
        assert np.abs(batch.log_probs - stale_lp).max() > 1.0
    finally:
        trainer.close()


def test_a_loaded_checkpoint_keeps_the_floor(tmp_path):
    train(_cfg(0), RunDir(tmp_path))
    cfg, policy, path = load_policy(tmp_path)
    assert cfg.policy.obs_norm_std_floor == FLOOR
    assert float(policy.obs_norm.std_floor) == FLOOR
    assert path.name.startswith("ckpt_")
