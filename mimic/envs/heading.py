"""`mimic/HumanoidHeadingAMP-v0`: AMP with a target heading and speed (scene `heading_amp`,
docs/deepmimic-reference.md §12).

Goal (3), appended to the observation: [cos Δ, −sin Δ, v*], Δ = target heading − character
heading. The target changes every U[0.2, 0.5] s: with probability 0.01 a sharp turn U[−π, π],
else Δheading ~ N(0, 0.15); the speed v* ~ U[1, 5] m/s is redrawn with probability 0.02.
Task reward exp(−k·max(0, v* − u)²), k = 0.25, u = COM speed along the target direction over
the last control step; 0 if u <= 0 or fallen. The env's reward is r_task; the AMP learner
mixes in its style reward (DeepMimic: 0.5·r_style + 0.5·r_task, algo.task_reward_lerp 0.5).
Observations and AMP features keep the root in the heading frame (humanoid3d_ctrl,
local-root AMP features); resets turn the reference to a random heading.
"""

import numpy as np

from mimic.envs.amp import HumanoidAMPEnv
from mimic.envs.reward import heading_task_reward

SPEED_RANGE = (1.0, 5.0)
CHANGE_INTERVAL = (0.2, 0.5)
SHARP_TURN_PROB = 0.01
TURN_STD = 0.15
SPEED_CHANGE_PROB = 0.02
VELOCITY_REWARD_SCALE = 0.25


class HumanoidHeadingAMPEnv(HumanoidAMPEnv):
    world_root = False
    local_root_amp = True
    default_reset = {"random_heading": True}
    goal_size = 3
    goal_bounds = ((-1.0, -1.0, 0.0), (1.0, 1.0, SPEED_RANGE[1]))

    def __init__(self, motion="run", **kwargs):
        kwargs.setdefault("episode_metrics", False)  # DeepMimic has no DTW test in task scenes
        super().__init__(motion=motion, **kwargs)

    def _reset_task(self) -> None:
        rng = self.np_random
        self.target_heading = self._sim.heading + float(rng.uniform(-np.pi, np.pi))
        self.target_speed = float(rng.uniform(*SPEED_RANGE))
        self._next_change = self.time + rng.uniform(*CHANGE_INTERVAL)

    def _goal(self) -> np.ndarray:
        delta = self.target_heading - self._sim.heading
        return np.array([np.cos(delta), -np.sin(delta), self.target_speed])

    def _task_step(self, com_before, fallen) -> dict:
        r = 0.0
        if not fallen:
            r = heading_task_reward(
                com_before,
                self._sim.com_pos,
                self.control_dt,
                self.target_heading,
                self.target_speed,
                VELOCITY_REWARD_SCALE,
            )
        rng = self.np_random
        if self.time >= self._next_change:
            if rng.uniform() < SHARP_TURN_PROB:
                self.target_heading += rng.uniform(-np.pi, np.pi)
            else:
                self.target_heading += rng.normal(0.0, TURN_STD)
            self.target_heading = float(np.angle(np.exp(1j * self.target_heading)))
            if rng.uniform() < SPEED_CHANGE_PROB:
                self.target_speed = float(rng.uniform(*SPEED_RANGE))
            self._next_change = self.time + rng.uniform(*CHANGE_INTERVAL)
        return {"reward_task": r}

    def _task_state(self) -> dict:
        return {
            "target_heading": self.target_heading,
            "target_speed": self.target_speed,
            "next_change": self._next_change,
        }

    def _set_task_state(self, state) -> None:
        self.target_heading = float(state["target_heading"])
        self.target_speed = float(state["target_speed"])
        self._next_change = float(state["next_change"])
