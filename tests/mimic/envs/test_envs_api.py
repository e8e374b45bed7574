"""The registered ids as Gymnasium envs: spaces, env checkers, determinism, pickling, vector
envs, rendering and argument errors."""

import os
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

from mimic.envs import AMP_ID, HEADING_AMP_ID, IMITATE_ID, HumanoidImitateEnv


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


CHECKED = [
    (IMITATE_ID, "walk"),
    (IMITATE_ID, "kick"),
    (IMITATE_ID, "cartwheel"),
    (AMP_ID, "spinkick"),
    (AMP_ID, "getup_facedown"),
    (HEADING_AMP_ID, "run"),
    (HEADING_AMP_ID, "walk"),
]


@pytest.mark.parametrize(("env_id", "clip"), CHECKED)
def test_gymnasium_env_checker_passes_without_warnings(env_id, clip):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, motion=clip)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", [IMITATE_ID, AMP_ID, HEADING_AMP_ID])
def test_stable_baselines3_env_checker_passes(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, motion="walk")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, warn=True)
    env.close()


def rollout(env, seed: int, actions: np.ndarray):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(np.r_[obs, reward, terminated, truncated, info["amp_obs"]])
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("env_id", [IMITATE_ID, HEADING_AMP_ID])
def test_same_seed_and_actions_give_identical_trajectories(env_id):
    actions = np.random.default_rng(7).uniform(-0.3, 0.3, size=(40, 28)).astype(np.float32)
    a = rollout(gym.make(env_id, motion="walk"), 11, actions)
    b = rollout(gym.make(env_id, motion="walk"), 11, actions)
    c = rollout(gym.make(env_id, motion="walk"), 12, actions)
    assert len(a) == len(b) > 5
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])  # another seed: another start time


def test_env_pickles_and_resumes_from_its_constructor_arguments():
    env = gym.make(
        IMITATE_ID,
        motion="spinkick",
        horizon=10.0,
        reward_weights={"com": 0.0},
        reset_options={"velocity_scale": 0.5},
    ).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.horizon == 10.0 and clone.reward_weights["com"] == 0.0
    assert clone.motion.name == "spinkick"
    o1, _ = env.reset(seed=5)
    o2, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)


def test_two_process_vector_env():
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(IMITATE_ID, motion="walk") for _ in range(2)]
    )
    try:
        obs, infos = envs.reset(seed=[1, 2])
        assert obs.shape == (2, 227)
        assert infos["amp_obs"].shape == (2, 226)
        for _ in range(5):
            obs, rewards, terminated, truncated, infos = envs.step(
                np.zeros((2, 28), dtype=np.float32)
            )
        assert obs.shape == (2, 227) and rewards.shape == (2,)
        assert np.all(np.isfinite(rewards))
        assert not np.array_equal(obs[0], obs[1])  # different seeds, different starts
    finally:
        envs.close()


def test_rgb_array_frames_with_and_without_the_ghost():
    plain = gym.make(
        IMITATE_ID, motion="walk", render_mode="rgb_array", render_width=96, render_height=64
    )
    ghost = gym.make(
        IMITATE_ID,
        motion="walk",
        render_mode="rgb_array",
        render_width=96,
        render_height=64,
        render_ghost=True,
    )
    plain.reset(seed=0)
    ghost.reset(seed=0)
    a = plain.render()
    b = ghost.render()
    assert a.shape == (64, 96, 3) and a.dtype == np.uint8
    assert a.std() > 1.0  # not a blank frame
    assert np.mean(np.abs(a.astype(int) - b.astype(int))) > 0.1  # the ghost is drawn
    plain.close()
    ghost.close()


def test_human_mode_needs_a_display():
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        pytest.skip("a display is present")
    assert "human" not in HumanoidImitateEnv.metadata["render_modes"]
    with pytest.raises(ValueError, match="display"):
        HumanoidImitateEnv(motion="walk", render_mode="human")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"motion": "no_such_clip"}, "no motion 'no_such_clip'"),
        ({"horizon": 0}, "horizon must be a positive number"),
        ({"control_hz": 29.0}, "whole number of physics steps"),
        ({"fall_bodies": ["tail"]}, "unknown fall body 'tail'"),
        ({"reward_weights": {"style": 1.0}}, "unknown reward weight 'style'"),
        ({"reset_options": {"speed": 2}}, "unknown reset option"),
        ({"render_mode": "ascii"}, "render_mode must be one of"),
    ],
)
def test_bad_constructor_arguments_are_named(kwargs, message):
    with pytest.raises((ValueError, FileNotFoundError), match=message):
        HumanoidImitateEnv(**{"motion": "walk", **kwargs})


def test_bad_actions_and_order_are_rejected():
    env = HumanoidImitateEnv(motion="walk")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(28))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(27))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(28, np.nan))
