"""The registered ids, their spaces, and the kinematic replay giving reward 1."""

import gymnasium as gym
import numpy as np
import pytest

import mimic.envs  # noqa: F401  (registers the ids)
from mimic.envs import AMP_ID, HEADING_AMP_ID, IMITATE_ID


@pytest.mark.parametrize(
    ("env_id", "obs_size"), [(IMITATE_ID, 227), (AMP_ID, 226), (HEADING_AMP_ID, 229)]
)
def test_spaces_and_one_step(env_id, obs_size):
    env = gym.make(env_id, motion="walk")
    assert env.observation_space.shape == (obs_size,)
    assert env.action_space.shape == (28,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (obs_size,) and obs.dtype == np.float32
    assert info["amp_obs"].shape == (226,)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert obs.shape == (obs_size,)
    assert np.isfinite(reward)
    assert {"time", "phase", "valid", "fallen", "amp_obs"} <= set(info)
    env.close()


def test_action_space_is_the_spec_normalisation():
    env = gym.make(IMITATE_ID, motion="walk")
    low, high = env.action_space.low, env.action_space.high
    # spherical components ±2π/π = ±2, revolute (mid ± 2·range)/(2·range) = ±1
    revolute = [9, 16, 20, 27]
    assert np.allclose(high[revolute], 1.0) and np.allclose(low[revolute], -1.0)
    others = np.setdiff1d(np.arange(28), revolute)
    assert np.allclose(high[others], 2.0) and np.allclose(low[others], -2.0)


def test_kinematic_replay_scores_one():
    env = gym.make(IMITATE_ID, motion="walk", kinematic=True)
    env.reset(seed=3)
    for _ in range(45):  # past one cycle wrap of the 1.27 s clip
        _, reward, terminated, truncated, info = env.step(np.zeros(28, dtype=np.float32))
        assert not terminated and not truncated
        assert reward == pytest.approx(1.0, abs=1e-9)
        assert info["valid"] and not info["fallen"]
