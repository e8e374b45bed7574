"""One policy module: the learner, rollout workers and loaded checkpoints build the same policy."""

from pathlib import Path

import numpy as np
import pytest
import torch

from mimic.errors import ConfigError
from mimic.learn.config import TrainConfig
from mimic.learn.policy import PolicySpec, load_policy, spec_for_run
from mimic.learn.train import Trainer, train
from mimic.runs.rundir import RunDir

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
            # what a copy rebuilt with the default floor (as rollout workers once did) would compute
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


def _humanoid_cfg(config_file: str) -> TrainConfig:
    import yaml

    doc = yaml.safe_load((Path(__file__).parents[3] / config_file).read_text())
    return TrainConfig.model_validate(doc)


@pytest.mark.parametrize(
    "config_file",
    ["configs/deepmimic_walk.yaml", "configs/amp_walk.yaml", "configs/amp_heading.yaml"],
)
def test_deepmimic_configs_explore_with_deepmimics_std_per_dimension(config_file):
    """std 0.05 in DeepMimic's units (CtCtrlUtil.cpp: σ = π per exp-map component, 2·range per
    hinge) is 0.05·σ rad of PD target, and the mean layer's init spread 0.01·σ."""
    import gymnasium as gym

    import mimic.envs  # noqa: F401

    cfg = _humanoid_cfg(config_file)
    assert cfg.policy.std_units == "deepmimic"
    spec, scaling = spec_for_run(cfg)
    torch.manual_seed(0)
    policy = spec.build()
    amap = gym.make(cfg.env.id).unwrapped._actions
    physical_std = policy.log_std.exp().double().numpy() * amap.half_range
    np.testing.assert_allclose(physical_std, 0.05 * amap.std, rtol=1e-6)
    spherical = np.isclose(amap.std, np.pi)
    assert spherical.sum() == 24 and np.allclose(physical_std[spherical], 0.05 * np.pi)
    # the mean layer's rows drawn from U[-0.01/u_i, 0.01/u_i]
    rows = policy.mean_net[-1].weight.detach().abs().amax(dim=1).double().numpy()
    bound = 0.01 / amap.spec_units
    assert np.all(rows <= bound + 1e-9) and np.all(rows > 0.9 * bound)


def test_deepmimic_units_on_an_env_without_them_are_refused():
    cfg = _cfg(0).model_copy(deep=True)
    cfg.policy.std_units = "deepmimic"
    with pytest.raises(ConfigError) as e:
        spec_for_run(cfg)
    assert e.value.field == "policy.std_units"


def test_a_policy_file_with_one_std_for_all_dimensions_still_builds():
    spec, _ = spec_for_run(_cfg(0))
    assert spec.init_std == 0.3  # "policy" units: the number as given, for every dimension
    doc = {**spec.to_dict(), "init_std": 0.3}
    policy = PolicySpec.from_dict(doc).build()
    np.testing.assert_allclose(policy.log_std.exp().numpy(), 0.3, rtol=1e-6)
