"""AMP features: from the clip alone, from the env along a kinematic replay, and from policy
observations (φ) all agree."""

import numpy as np
import pytest

from mimic.envs import (
    HumanoidAMPEnv,
    HumanoidHeadingAMPEnv,
    HumanoidImitateEnv,
    amp_features_at_times,
    amp_features_from_observations,
    expert_amp_observations,
)
from mimic.envs.amp_features import POSE_BLOCK, AmpLayout
from mimic.motion import load_motion, motion_path

ZERO = np.zeros(28, dtype=np.float32)


def replay(env, t0: float, steps: int):
    """amp_obs and times of a kinematic replay from t0 (reset included)."""
    _, info = env.reset(seed=0, options={"time": t0})
    feats, times = [info["amp_obs"]], [info["time"]]
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(ZERO)
        feats.append(info["amp_obs"])
        times.append(info["time"])
        assert not (terminated or truncated)
    return np.array(feats), np.array(times)


@pytest.mark.parametrize(
    ("cls", "clip", "t0", "local_root"),
    [
        (HumanoidImitateEnv, "walk", 0.5, False),  # past a cycle wrap and re-sync
        (HumanoidAMPEnv, "spinkick", 0.3, False),
        (HumanoidHeadingAMPEnv, "run", 0.2, True),  # random heading, heading-frame root
    ],
)
def test_clip_features_match_the_env_along_a_kinematic_replay(cls, clip, t0, local_root):
    env = cls(motion=clip, kinematic=True)
    feats, times = replay(env, t0, 45)
    want = amp_features_at_times(
        env.motion, times, AmpLayout(env.motion.skeleton), local_root=local_root
    )
    np.testing.assert_allclose(feats, want, atol=2e-5)  # amp_obs is float32


@pytest.mark.parametrize(("cls", "phase"), [(HumanoidImitateEnv, True), (HumanoidAMPEnv, False)])
def test_features_from_observations_match_amp_obs(cls, phase):
    env = cls(motion="walk")
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(0)
    prev = obs
    for _ in range(20):
        obs, _, terminated, truncated, info = env.step(
            rng.uniform(-0.2, 0.2, 28).astype(np.float32)
        )
        phi = amp_features_from_observations(obs, prev, env.motion.skeleton, phase=phase)
        np.testing.assert_allclose(phi, info["amp_obs"], rtol=1e-4, atol=2e-4)
        prev = obs
        if terminated or truncated:
            break
    # batched: many transitions at once
    batch = amp_features_from_observations(
        np.stack([obs, prev]), np.stack([prev, prev]), env.motion.skeleton, phase
    )
    assert batch.shape == (2, 226)


def test_expert_samples_from_the_clip():
    motion = load_motion(motion_path("walk"))
    x = expert_amp_observations(motion, 64, np.random.default_rng(0))
    assert x.shape == (64, 226) and np.all(np.isfinite(x))
    layout = AmpLayout(motion.skeleton)
    pads = np.setdiff1d(np.arange(6, 42), np.r_[layout.vel_sph.ravel(), layout.vel_rev])
    assert len(pads) == 8
    np.testing.assert_array_equal(x[:, 2 * POSE_BLOCK + pads], 0.0)  # the zero pads
    # root height first; the walk's pelvis is about 0.85 m up
    assert np.all((x[:, 0] > 0.75) & (x[:, 0] < 0.95))


def test_expert_transitions_wrap_cyclic_clips_and_clamp_acyclic_ones():
    layout = AmpLayout(load_motion(motion_path("walk")).skeleton)
    walk = load_motion(motion_path("walk"))
    early = amp_features_at_times(walk, np.array([0.01]), layout)
    a_cycle_later = amp_features_at_times(walk, np.array([0.01 + walk.duration]), layout)
    np.testing.assert_allclose(early, a_cycle_later, atol=1e-9)  # t − dt wrapped round
    kick = load_motion(motion_path("kick"))
    start = amp_features_at_times(kick, np.array([0.0]), layout)
    # acyclic: the previous time clamps to the first frame, so both pose blocks are equal
    np.testing.assert_allclose(
        start[0, :POSE_BLOCK], start[0, POSE_BLOCK : 2 * POSE_BLOCK], atol=1e-12
    )
