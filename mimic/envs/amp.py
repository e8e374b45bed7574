"""`mimic/HumanoidAMP-v0`: adversarial motion priors on a single clip (scene `imitate_amp`).

Observation 226 (no phase, world-frame root). The env gives what it owns: `info["amp_obs"]`,
the agent's transition features φ(s_t, s_{t−1}), and `expert_transitions()`, the same features
drawn from its clip. The discriminator and the style reward belong to the learner
(mimic/learn/amp.py). The env's own reward is the task reward: 0 here, the heading task's in
mimic/HumanoidHeadingAMP-v0.
"""

from mimic.envs.amp_features import ExpertTransitions
from mimic.envs.base import HumanoidEnv
from mimic.motion import load_motion, motion_path


class HumanoidAMPEnv(HumanoidEnv):
    phase_input = False
    world_root = True
    local_root_amp = False
    end_at_clip_end = False

    @classmethod
    def expert_transitions(cls, motion, control_hz: float = 30.0) -> ExpertTransitions:
        """The expert side of AMP for an env made with these options: the clip's transitions
        one control period apart, in this env's root frame — without building the env."""
        return ExpertTransitions(
            load_motion(motion_path(motion)), 1.0 / control_hz, cls.local_root_amp
        )

    def _reward(self, fallen, task):
        r_task = task.get("reward_task", 0.0)
        return r_task, {"reward_task": r_task}
