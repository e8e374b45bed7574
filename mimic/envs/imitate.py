"""`mimic/HumanoidImitate-v0`: DeepMimic motion tracking (scene `imitate`;
docs/deepmimic-reference.md §4-§7).

Observation 227 = phase + the 226 state features (world-frame root); reward = the 5-term
imitation reward, 0 once a fall body touches the ground; an acyclic clip ends the episode
(terminated) when its reference time reaches the end.
"""

from collections.abc import Mapping

from gymnasium.utils import EzPickle

from mimic.envs.base import HumanoidEnv
from mimic.envs.reward import check_weights, imitation_reward


class HumanoidImitateEnv(HumanoidEnv):
    phase_input = True
    world_root = True
    end_at_clip_end = True

    def __init__(self, motion="walk", reward_weights: Mapping[str, float] | None = None, **kwargs):
        super().__init__(motion=motion, **kwargs)
        EzPickle.__init__(self, motion=motion, reward_weights=reward_weights, **kwargs)
        self.reward_weights = check_weights(reward_weights)

    def _reward(self, fallen, task):
        total, terms = imitation_reward(self._imitation_errors(), self.reward_weights)
        info = {f"reward_{k}": v for k, v in terms.items()}
        return (0.0 if fallen else total), info
