"""Adversarial motion priors (docs/deepmimic-reference.md §8-§9): PPO on a style reward from a
least-squares discriminator over 226-D transition features φ(s_t, s_{t-1}).

    L_D = ½·( mean_expert ½(D(x) - 1)² + mean_agent ½(D(x) + 1)² )
        + w_gp · ½·mean_expert ‖∇_x D(x)‖²        (x: the normalised expert input)
        + w_logit · ½‖W_logit‖² + w_decay · ½ Σ‖W‖²

    r_style = scale · max(0, 1 - ¼·(D(x) - 1)²)         (scale 2: r ∈ [0, 2])
    r       = (1 - λ)·r_style + λ·r_task

Agent features come from the env's info["amp_obs"]; expert features are drawn from the clip
(one per agent step) by the env's ExpertTransitions. Both go through fixed-size replay
buffers. Each iteration updates D on them first and then rewards the batch with the new D.
The discriminator and the style reward are this learner's alone: the env's reward is the task
reward r_task.
"""

import json

import numpy as np
import torch

from mimic.envs.amp_features import ExpertTransitions
from mimic.learn.adversarial import AdversarialCheckpoint, disc_steps, regularised, score_terms
from mimic.learn.config import AMPConfig
from mimic.learn.discriminator_update import input_gradient_penalty, train_discriminator
from mimic.learn.networks import Discriminator, GaussianPolicy, ValueFunction, device_of
from mimic.learn.ppo import PPO
from mimic.learn.replay import ReplayBuffer
from mimic.learn.rollout import Batch


def lsgan_loss(d_expert: torch.Tensor, d_agent: torch.Tensor) -> torch.Tensor:
    return 0.5 * (0.5 * (d_expert - 1).pow(2).mean() + 0.5 * (d_agent + 1).pow(2).mean())


def gradient_penalty(disc: Discriminator, x_norm: torch.Tensor) -> torch.Tensor:
    """½·mean ‖∇_x D(x)‖² at normalised inputs, differentiable w.r.t. D's weights."""
    x = x_norm.detach().requires_grad_(True)
    return input_gradient_penalty(disc.forward_normalised(x), x)


def style_reward(logits: torch.Tensor, scale: float) -> torch.Tensor:
    return scale * (1 - 0.25 * (logits - 1).pow(2)).clamp_min(0)


class AMP(AdversarialCheckpoint):
    info_keys = ["amp_obs"]
    needs_rollouts = True

    def __init__(
        self,
        policy: GaussianPolicy,
        value: ValueFunction,
        cfg: AMPConfig,
        expert: ExpertTransitions,
        seed: int,
    ):
        self.cfg = cfg
        self.ppo = PPO(policy, value, cfg)
        self.expert = expert
        self.expert_rng = np.random.default_rng([seed, 0xA3])
        dim = expert.size
        d = cfg.disc
        self.disc = Discriminator(dim, d.hidden, d.init_output_scale, d.obs_norm_samples)
        self.disc.to(device_of(policy))
        self.disc_opt = torch.optim.Adam(self.disc.parameters(), lr=d.lr)
        self.expert_buffer = ReplayBuffer(cfg.expert_buffer, dim)
        self.agent_buffer = ReplayBuffer(cfg.agent_buffer, dim)

    def update(self, batch: Batch, generator: torch.Generator) -> dict[str, float]:
        cfg = self.cfg
        agent = torch.as_tensor(batch.extras["amp_obs"])  # buffers live on the CPU
        expert = torch.as_tensor(self.expert.sample(len(batch), self.expert_rng))
        dev = device_of(self.disc)
        self.disc.in_norm.update(torch.cat([expert, agent]).to(dev))
        # The discriminator learns from this batch first; the style reward the policy is
        # trained on is the updated one's (DeepMimic's amp_agent.py: _update_disc, then PPO).
        self.expert_buffer.add(expert, generator)
        self.agent_buffer.add(agent, generator)
        disc_stats = self.update_discriminator(len(batch), generator)
        with torch.no_grad():
            logits = self.disc(agent.to(dev))
            r_style = style_reward(logits, cfg.style_reward_scale).cpu().numpy()
        rewards = (1 - cfg.task_reward_lerp) * r_style + cfg.task_reward_lerp * batch.rewards
        stats = self.ppo.update(batch, generator, rewards=rewards)
        stats.update(disc_stats)
        stats["style_reward_mean"] = float(r_style.mean())
        stats["learned_episode_return"] = batch.mean_episode_sum(rewards)
        stats["task_reward_mean"] = float(batch.rewards.mean())
        return stats

    def discriminator_loss(
        self, d_e: torch.Tensor, d_a: torch.Tensor, x_e: torch.Tensor, x_a: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """L_D of the module docstring at the logits of normalised inputs x_e, x_a."""
        gan = lsgan_loss(d_e, d_a)
        gp = gradient_penalty(self.disc, x_e)
        loss = regularised(gan + self.cfg.grad_penalty * gp, self.disc, self.cfg.disc)
        return loss, {"disc_loss": gan, "disc_grad_penalty": gp, **score_terms(d_e, d_a)}

    def update_discriminator(self, n: int, generator: torch.Generator) -> dict[str, float]:
        d = self.cfg.disc

        def draw() -> tuple[torch.Tensor, torch.Tensor]:
            dev = device_of(self.disc)
            expert = self.expert_buffer.sample(d.batch_size, generator).to(dev)
            agent = self.agent_buffer.sample(d.batch_size, generator).to(dev)
            return self.disc.in_norm(expert), self.disc.in_norm(agent)

        return train_discriminator(
            self.disc.forward_normalised,
            self.disc_opt,
            draw,
            self.discriminator_loss,
            disc_steps(d, n),
        )

    def extra_state(self) -> dict:
        return {
            "expert_buffer": self.expert_buffer.state(),
            "agent_buffer": self.agent_buffer.state(),
            "expert_rng": json.dumps(self.expert_rng.bit_generator.state),
        }

    def load_extra_state(self, state: dict) -> None:
        self.expert_buffer.load_state(state["expert_buffer"])
        self.agent_buffer.load_state(state["agent_buffer"])
        self.expert_rng.bit_generator.state = json.loads(state["expert_rng"])
