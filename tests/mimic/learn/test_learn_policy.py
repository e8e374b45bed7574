"""One policy module: the learner, rollout workers and loaded checkpoints build the same policy."""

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


def test_worker_and_learner_act_with_the_same_normaliser(tmp_path):
    trainer = Trainer(_cfg(1), RunDir(tmp_path))
    try:
        trainer.step()  # the normaliser now has statistics, some std below the floor
        norm = trainer.policy.obs_norm
        raw_std = (norm.m2 / norm.count).sqrt()
        assert (raw_std < FLOOR).any()
        batch = trainer.workers.collect(trainer.actor, 1, 200, rate=0.0)  # mean actions only
        obs, actions = torch.as_tensor(batch.obs), torch.as_tensor(batch.actions)
        with torch.no_grad():
            learner_mean = trainer.policy.mean_action(obs)
            # what a worker with the default floor (the bug of issue 8) would have done
            stale = PolicySpec.from_dict({**trainer.spec.to_dict(), "obs_norm_std_floor": 0.02})
            stale_policy = stale.build()
            stale_policy.load_state_dict(trainer.policy.state_dict())
            stale_policy.obs_norm.std_floor.fill_(0.02)
            stale_mean = stale_policy.mean_action(obs)
        assert torch.allclose(actions, learner_mean, atol=1e-6)
        assert not torch.allclose(actions, stale_mean, atol=1e-3)
    finally:
        trainer.close()


def test_a_loaded_checkpoint_keeps_the_floor(tmp_path):
    train(_cfg(0), RunDir(tmp_path))
    cfg, policy, path = load_policy(tmp_path)
    assert cfg.policy.obs_norm_std_floor == FLOOR
    assert float(policy.obs_norm.std_floor) == FLOOR
    assert path.name.startswith("ckpt_")
