"""What AMP and GAIL share: a PPO learner driven by a learned reward, plus a discriminator
and its optimiser, all three saved in and restored from a checkpoint."""

from torch import nn


class AdversarialCheckpoint:
    """Checkpoint plumbing for learners with `self.ppo`, `self.disc` and `self.disc_opt`."""

    def networks(self) -> dict[str, nn.Module]:
        return {**self.ppo.networks(), "discriminator": self.disc}

    def optimiser_states(self) -> dict:
        return {**self.ppo.optimiser_states(), "discriminator": self.disc_opt.state_dict()}

    def load_optimiser_states(self, states: dict) -> None:
        self.ppo.load_optimiser_states(states)
        self.disc_opt.load_state_dict(states["discriminator"])
