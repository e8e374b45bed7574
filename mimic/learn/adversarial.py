"""What AMP and GAIL share: a PPO learner driven by a learned reward, plus a discriminator
and its optimiser, all three saved in and restored from a checkpoint; and the parts of the
discriminator update that come from their common DiscriminatorConfig (the number of steps,
the weight regularisers, the logged scores)."""

import math

import torch
from torch import nn

from mimic.learn.config import DiscriminatorConfig
from mimic.learn.discriminator_update import classifier_accuracy
from mimic.learn.networks import Discriminator, weight_l2


def disc_steps(d: DiscriminatorConfig, samples: int) -> int:
    """Enough mini-batches to see each of an iteration's samples about steps_per_batch times."""
    return math.ceil(d.steps_per_batch * samples / d.batch_size)


def regularised(loss: torch.Tensor, disc: Discriminator, d: DiscriminatorConfig) -> torch.Tensor:
    """loss + w_logit·½‖W_logit‖² + w_decay·½Σ‖W‖², added in that order."""
    loss = loss + d.logit_reg * (0.5 * disc.logit.weight.pow(2).sum())
    return loss + d.weight_decay * weight_l2(disc)


def score_terms(logit_expert: torch.Tensor, logit_agent: torch.Tensor) -> dict[str, torch.Tensor]:
    """The logged terms besides the loss: the expert is the positive class."""
    return {
        "disc_accuracy": classifier_accuracy(logit_expert, logit_agent),
        "disc_expert_score": logit_expert.mean(),
        "disc_agent_score": logit_agent.mean(),
    }


class AdversarialCheckpoint:
    """Checkpoint plumbing for learners with `self.ppo`, `self.disc` and `self.disc_opt`."""

    def networks(self) -> dict[str, nn.Module]:
        return {**self.ppo.networks(), "discriminator": self.disc}

    def optimiser_states(self) -> dict:
        return {**self.ppo.optimiser_states(), "discriminator": self.disc_opt.state_dict()}

    def load_optimiser_states(self, states: dict) -> None:
        self.ppo.load_optimiser_states(states)
        self.disc_opt.load_state_dict(states["discriminator"])
