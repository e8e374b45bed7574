"""`mimic/HumanoidAMP-v0`: adversarial motion priors on a single clip (scene `imitate_amp`).

Observation 226 (no phase, world-frame root). Reward = style_weight·r_style (+ task_weight·
r_task in goal envs), r_style = 2·max(0, 1 − 0.25·(d − 1)²) with d = discriminator(amp_obs),
the logit of a callable the caller passes (it must pickle for vector envs); without one the
style term is 0. Learners usually score `info["amp_obs"]` in batches themselves.
"""

from collections.abc import Callable

import numpy as np
from gymnasium.utils import EzPickle

from mimic.envs.base import HumanoidEnv
from mimic.envs.reward import style_reward

Discriminator = Callable[[np.ndarray], float]


class HumanoidAMPEnv(HumanoidEnv):
    phase_input = False
    world_root = True
    local_root_amp = False
    end_at_clip_end = False

    def __init__(
        self,
        motion="walk",
        discriminator: Discriminator | None = None,
        style_weight: float = 1.0,
        task_weight: float = 0.0,
        **kwargs,
    ):
        super().__init__(motion=motion, **kwargs)
        EzPickle.__init__(
            self,
            motion=motion,
            discriminator=discriminator,
            style_weight=style_weight,
            task_weight=task_weight,
            **kwargs,
        )
        for name, w in (("style_weight", style_weight), ("task_weight", task_weight)):
            if isinstance(w, bool) or not isinstance(w, int | float) or not np.isfinite(w) or w < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {w!r}")
        if discriminator is not None and not callable(discriminator):
            raise ValueError(f"discriminator must be callable, got {type(discriminator).__name__}")
        self.discriminator = discriminator
        self.style_weight = float(style_weight)
        self.task_weight = float(task_weight)

    def set_discriminator(self, discriminator: Discriminator | None) -> None:
        """Swap the discriminator (e.g. through VectorEnv.call after a learner update)."""
        if discriminator is not None and not callable(discriminator):
            raise ValueError(f"discriminator must be callable, got {type(discriminator).__name__}")
        self.discriminator = discriminator

    def _reward(self, fallen, amp_obs, task):
        style = 0.0 if self.discriminator is None else style_reward(self.discriminator(amp_obs))
        r_task = task.get("reward_task", 0.0)
        reward = self.style_weight * style + self.task_weight * r_task
        return reward, {"reward_style": style, "reward_task": r_task}
