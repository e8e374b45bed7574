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


def test_action_box_spans_the_spec_bounds():
    env = gym.make(IMITATE_ID, motion="walk")
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    amap = env.unwrapped._actions
    revolute = [9, 16, 20, 27]  # knees and elbows
    spherical = np.setdiff1d(np.arange(28), revolute)
    # spherical: ±2π; knee [-3.14, 0] -> -1.57 ± 6.28, elbow [0, 3.14] -> 1.57 ± 6.28
    assert np.allclose(amap.to_physical(np.ones(28))[spherical], 2 * np.pi)
    assert np.allclose(amap.to_physical(-np.ones(28))[spherical], -2 * np.pi)
    assert np.allclose(amap.to_physical(np.zeros(28))[revolute], [-1.57, 1.57, -1.57, 1.57])
    assert np.allclose(amap.to_physical(np.ones(28))[revolute], [4.71, 7.85, 4.71, 7.85])
    # the spec's σ: π for exp-map components, 2·range for angles
    assert np.allclose(amap.std[spherical], np.pi) and np.allclose(amap.std[revolute], 6.28)
    assert np.allclose(amap.spec_units[spherical], 2.0) and np.allclose(
        amap.spec_units[revolute], 1.0
    )


def test_kinematic_replay_scores_one():
    env = gym.make(IMITATE_ID, motion="walk", kinematic=True)
    env.reset(seed=3)
    for _ in range(45):  # past one cycle wrap of the 1.27 s clip
        _, reward, terminated, truncated, info = env.step(np.zeros(28, dtype=np.float32))
        assert not terminated and not truncated
        assert reward == pytest.approx(1.0, abs=1e-9)
        assert info["valid"] and not info["fallen"]
