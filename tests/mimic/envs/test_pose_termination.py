"""The training-time pose termination: an episode ends at the first step whose pose error
(time-aligned frame cost) exceeds the threshold, and never on the reference itself."""

import numpy as np
import pytest

from mimic.envs import HumanoidImitateEnv

ZERO = np.zeros(28, dtype=np.float32)


def _steps_until_end(env: HumanoidImitateEnv, limit: int = 300) -> tuple[int, dict]:
    env.reset(seed=3, options={"time": 0.2})
    for k in range(1, limit + 1):
        _, _, terminated, truncated, info = env.step(ZERO)
        if terminated or truncated:
            return k, info
    return limit, info


def test_pose_termination_ends_a_straying_episode_before_the_fall():
    free, _ = _steps_until_end(HumanoidImitateEnv(motion="walk"))
    strict, info = _steps_until_end(HumanoidImitateEnv(motion="walk", pose_termination=0.05))
    assert strict < free
    assert not info["fallen"]
    assert info["pose_error"] > 0.0


def test_pose_termination_never_fires_on_the_kinematic_replay():
    env = HumanoidImitateEnv(motion="walk", kinematic=True, pose_termination=1e-6)
    env.reset(seed=0, options={"time": 0.0})
    for _ in range(60):
        _, _, terminated, _, _ = env.step(ZERO)
        assert not terminated


def test_pose_termination_needs_the_episode_metrics():
    with pytest.raises(ValueError, match="pose_termination"):
        HumanoidImitateEnv(motion="walk", pose_termination=0.3, episode_metrics=False)
    with pytest.raises(ValueError, match="pose_termination"):
        HumanoidImitateEnv(motion="walk", pose_termination=-1.0)
