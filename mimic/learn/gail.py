"""GAIL and GAIfO: PPO on the reward of a cross-entropy discriminator
(docs/deepmimic-reference.md §13).

GAIL's discriminator sees (s, a); GAIfO's sees (s, s') and so needs no expert actions.
With D(x) = σ(logit(x)) the probability that x is the expert's:

    L_D = -mean_expert log D(x) - mean_agent log(1 - D(x))   (+ optional regularisers)
    r   = -log(1 - D(x)) = softplus(logit(x))                 (mixed with the task reward)
"""

import numpy as np
import torch
import torch.nn.functional as F

from mimic.learn.adversarial import AdversarialCheckpoint, disc_steps, regularised, score_terms
from mimic.learn.config import GAILConfig
from mimic.learn.discriminator_update import train_discriminator
from mimic.learn.networks import Discriminator, GaussianPolicy, ValueFunction, device_of
from mimic.learn.ppo import PPO
from mimic.learn.rollout import Batch


def cross_entropy_loss(logit_expert: torch.Tensor, logit_agent: torch.Tensor) -> torch.Tensor:
    expert = F.binary_cross_entropy_with_logits(logit_expert, torch.ones_like(logit_expert))
    agent = F.binary_cross_entropy_with_logits(logit_agent, torch.zeros_like(logit_agent))
    return expert + agent


def gail_reward(logits: torch.Tensor) -> torch.Tensor:
    return F.softplus(logits)  # -log(1 - σ(l))


class GAIL(AdversarialCheckpoint):
    info_keys: list[str] = []
    needs_rollouts = True

    def __init__(
        self,
        policy: GaussianPolicy,
        value: ValueFunction,
        cfg: GAILConfig,
        data: dict[str, np.ndarray],
    ):
        """`data`: the demonstrations (obs, actions and/or next_obs; mimic.learn.expert)."""
        self.cfg = cfg
        self.ppo = PPO(policy, value, cfg)
        second = "actions" if cfg.name == "gail" else "next_obs"
        if second not in data:
            raise ValueError(f"{cfg.name} needs expert {second!r}, the expert data has none")
        self.expert = torch.as_tensor(np.concatenate([data["obs"], data[second]], axis=1))
        d = cfg.disc
        self.disc = Discriminator(
            self.expert.shape[1], d.hidden, d.init_output_scale, d.obs_norm_samples
        ).to(device_of(policy))
        self.expert = self.expert.to(device_of(policy))
        self.disc.in_norm.update(self.expert)
        self.disc_opt = torch.optim.Adam(self.disc.parameters(), lr=d.lr)

    def disc_inputs(self, batch: Batch) -> torch.Tensor:
        second = batch.actions if self.cfg.name == "gail" else batch.next_obs
        x = np.concatenate([batch.obs, second], axis=1)
        return torch.as_tensor(x, device=device_of(self.disc))

    def update(self, batch: Batch, generator: torch.Generator) -> dict[str, float]:
        cfg = self.cfg
        agent = self.disc_inputs(batch)
        with torch.no_grad():
            r_gail = gail_reward(self.disc(agent)).cpu().numpy().astype(np.float64)
        rewards = (1 - cfg.task_reward_lerp) * r_gail + cfg.task_reward_lerp * batch.rewards
        stats = self.ppo.update(batch, generator, rewards=rewards)
        stats.update(self.update_discriminator(agent, generator))
        stats["gail_reward_mean"] = float(r_gail.mean())
        stats["learned_episode_return"] = batch.mean_episode_sum(rewards)
        return stats

    def discriminator_loss(
        self, le: torch.Tensor, la: torch.Tensor, e: torch.Tensor, a: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        ce = cross_entropy_loss(le, la)
        return regularised(ce, self.disc, self.cfg.disc), {"disc_loss": ce, **score_terms(le, la)}

    def update_discriminator(self, agent: torch.Tensor, generator) -> dict[str, float]:
        d = self.cfg.disc

        def draw() -> tuple[torch.Tensor, torch.Tensor]:
            e = torch.randint(0, len(self.expert), (d.batch_size,), generator=generator)
            a = torch.randint(0, len(agent), (d.batch_size,), generator=generator)
            return self.expert[e], agent[a]

        steps = disc_steps(d, len(agent))
        return train_discriminator(self.disc, self.disc_opt, draw, self.discriminator_loss, steps)

    def extra_state(self) -> dict:
        return {}

    def load_extra_state(self, state: dict) -> None:
        pass
