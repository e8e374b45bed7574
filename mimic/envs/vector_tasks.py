"""The batched imitate, AMP and heading-AMP envs (vector.py): each single env's reward and
task (imitate.py, amp.py, heading.py) over the slots of a batch."""

from typing import Any

import numpy as np

from mimic.envs import heading as hd
from mimic.envs import step_kernel as sk
from mimic.envs import vector_kernel as vk
from mimic.envs.amp import HumanoidAMPEnv
from mimic.envs.heading import HumanoidHeadingAMPEnv
from mimic.envs.imitate import HumanoidImitateEnv
from mimic.envs.reward import IMITATION_SCALES
from mimic.envs.vector import HumanoidVectorEnv


class ImitateVectorEnv(HumanoidVectorEnv):
    env_class = HumanoidImitateEnv

    def _reward(self, ids, fallen, rows, task):
        sim = self._sim
        errors = np.empty((ids.size, len(sk.ERRORS)))
        vk.imitation_errors(
            ids, self.joint_pos, self.body_rot, self.body_vel, self.body_angvel, self.local_rot,
            self.local_angvel, self.root_vel, self.misc, sim.mass_fraction, sim.joint_weights,
            sim.joint_end_effectors, rows, self._offset, errors,
        )  # fmt: skip
        # r = Σ_k w_k·exp(−s_k·E_k) / Σ_k w_k (reward.imitation_reward), 0 once fallen
        weights = self.engine.reward_weights
        terms, total = {}, 0.0
        for c, name in enumerate(sk.ERRORS):
            term = np.exp(-IMITATION_SCALES[name] * errors[:, c])
            terms[f"reward_{name}"] = term
            total = total + weights[name] * term
        total = total / sum(weights.values())
        return np.where(fallen, 0.0, total), terms


class AMPVectorEnv(HumanoidVectorEnv):
    env_class = HumanoidAMPEnv

    def _reward(self, ids, fallen, rows, task):
        r_task = task.get("reward_task", np.zeros(ids.size))
        return r_task, {"reward_task": r_task}


class HeadingAMPVectorEnv(AMPVectorEnv):
    """Per slot a target heading and speed (heading.py); the redraws use the slot's generator
    in the single env's order."""

    env_class = HumanoidHeadingAMPEnv

    def __init__(self, num_envs: int = 1, nthread: int = 1, **kwargs):
        super().__init__(num_envs, nthread, **kwargs)
        self._target_heading = np.zeros(num_envs)
        self._target_speed = np.zeros(num_envs)
        self._next_change = np.zeros(num_envs)

    def _load_task(self, i, state):
        self._target_heading[i] = state["target_heading"]
        self._target_speed[i] = state["target_speed"]
        self._next_change[i] = state["next_change"]

    def _task_state(self, i) -> dict[str, Any]:
        return {
            "target_heading": float(self._target_heading[i]),
            "target_speed": float(self._target_speed[i]),
            "next_change": float(self._next_change[i]),
        }

    def _goal(self, ids):
        delta = self._target_heading[ids] - self.misc[ids, sk.MISC_HEADING]
        return np.stack([np.cos(delta), -np.sin(delta), self._target_speed[ids]], axis=1)

    def _task_step(self, ids, com_before, fallen):
        # exp(−k·e²), e = max(0, v* − u), u = COM speed along the target heading
        # (reward.heading_task_reward); 0 if u <= 0 or fallen
        heading, speed = self._target_heading[ids], self._target_speed[ids]
        moved = self.misc[ids, sk.MISC_COM : sk.MISC_COM + 3] - com_before
        u = (moved[:, 0] * np.cos(heading) + moved[:, 2] * -np.sin(heading)) / self.dt
        e = np.maximum(0.0, speed - u)
        r = np.where(fallen | (u <= 0.0), 0.0, np.exp(-hd.VELOCITY_REWARD_SCALE * e * e))
        th, speed = self._target_heading, self._target_speed  # the redraws write these
        t = self._t0 + self._k * self.dt
        for i in ids[t[ids] >= self._next_change[ids]]:  # a redraw every 0.2-0.5 s
            rng = self._rngs[i]
            if rng.uniform() < hd.SHARP_TURN_PROB:
                th[i] += rng.uniform(-np.pi, np.pi)
            else:
                th[i] += rng.normal(0.0, hd.TURN_STD)
            th[i] = float(np.angle(np.exp(1j * th[i])))
            if rng.uniform() < hd.SPEED_CHANGE_PROB:
                speed[i] = float(rng.uniform(*hd.SPEED_RANGE))
            self._next_change[i] = t[i] + rng.uniform(*hd.CHANGE_INTERVAL)
        return {"reward_task": r}
