"""The heading env's goal: [cos Δ, −sin Δ, v*] appended to the observation, redrawn on its
schedule, and the task reward in the total."""

import numpy as np

from mimic.envs import HumanoidHeadingAMPEnv
from mimic.envs.character_state import heading
from mimic.envs.heading import CHANGE_INTERVAL, SPEED_RANGE


def test_goal_is_the_heading_difference_and_target_speed():
    env = HumanoidHeadingAMPEnv(motion="run")
    obs, _ = env.reset(seed=3)
    delta = env.target_heading - heading(env.simulated_state().root_rot)
    np.testing.assert_allclose(
        obs[-3:], [np.cos(delta), -np.sin(delta), env.target_speed], atol=1e-6
    )
    assert SPEED_RANGE[0] <= env.target_speed <= SPEED_RANGE[1]


def test_goal_changes_on_its_schedule():
    env = HumanoidHeadingAMPEnv(motion="run", kinematic=True)
    env.reset(seed=1)
    headings = [env.target_heading]
    steps = int(np.ceil(3 * CHANGE_INTERVAL[1] * env.control_hz))
    for _ in range(steps):
        env.step(np.zeros(28, dtype=np.float32))
        headings.append(env.target_heading)
    changes = np.count_nonzero(np.diff(headings))
    assert changes >= 3  # at least one change per 0.5 s


def test_reward_is_the_task_reward():
    env = HumanoidHeadingAMPEnv(motion="run", kinematic=True)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(28, dtype=np.float32))
    assert reward == info["reward_task"] and 0.0 <= reward <= 1.0  # style: the learner's
