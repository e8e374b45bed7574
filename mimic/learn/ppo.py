"""Proximal policy optimisation with the clipped surrogate (docs/deepmimic-reference.md §10).

For each minibatch of stochastic samples, with ρ = π_θ(a|s) / π_old(a|s):

    L_clip   = -mean min(ρ·Â, clip(ρ, 1-ε, 1+ε)·Â)
    L_bound  = ½·mean Σ_j (max(0, μ_j - hi_j) + max(0, lo_j - μ_j))²   (mean stays in the box)
    L_actor  = L_clip + w_bound·L_bound + w_decay·½‖W‖² - c_ent·H[π_θ(·|s)]

Advantages are standardised over the batch and clipped to ±advantage_clip (DeepMimic: 4).
With `kl_target` set, the actor's step size adapts once per iteration to the mean
approximate KL(π_old‖π_θ) of the iteration's last epoch: ÷1.5 above 2·kl_target, ×1.5
below kl_target/2, kept within [actor_lr/KL_LR_RANGE, actor_lr·KL_LR_RANGE]. The step size
lives in the optimiser's state, so it is checkpointed and resumed with it.
Only stochastic samples enter the actor loss (a mean action has no exploration to credit);
the critic fits TD(λ) targets over all samples.
"""

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from mimic.learn.config import PPOConfig
from mimic.learn.critic import advantages_and_targets, fit_critic
from mimic.learn.networks import GaussianPolicy, ValueFunction, device_of, weight_l2
from mimic.learn.rollout import Batch

KL_LR_FACTOR = 1.5  # multiplicative step of the adaptive step size
KL_LR_RANGE = 30.0  # how far from actor_lr it may move, either way


def clipped_surrogate(
    log_probs: torch.Tensor, old_log_probs: torch.Tensor, advantages: torch.Tensor, clip: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(L_clip, fraction of samples whose ratio was clipped, approximate KL(old‖new))."""
    log_ratio = log_probs - old_log_probs
    ratio = log_ratio.exp()
    unclipped = ratio * advantages
    clipped = ratio.clamp(1 - clip, 1 + clip) * advantages
    loss = -torch.minimum(unclipped, clipped).mean()
    clip_frac = ((ratio - 1).abs() > clip).float().mean()
    approx_kl = ((ratio - 1) - log_ratio).mean()  # ≥ 0, unbiased estimator of KL(old‖new)
    return loss, clip_frac, approx_kl


def action_bound_loss(mean: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    violation = (mean - high).clamp_min(0) + (low - mean).clamp_min(0)
    return 0.5 * violation.pow(2).sum(-1).mean()


def standardise(adv: np.ndarray, clip: float | None) -> np.ndarray:
    adv = (adv - adv.mean()) / (adv.std() + 1e-5)
    return np.clip(adv, -clip, clip) if clip else adv


@dataclass
class PolicyBatch:
    """Tensors for the actor update (stochastic samples only)."""

    obs: torch.Tensor
    actions: torch.Tensor
    old_log_probs: torch.Tensor
    advantages: torch.Tensor


class PPO:
    """The learner for an env's own reward; AMP and GAIL hand it their learned reward."""

    info_keys: list[str] = []
    needs_rollouts = True

    def __init__(self, policy: GaussianPolicy, value: ValueFunction, cfg: PPOConfig):
        self.policy, self.value, self.cfg = policy, value, cfg
        actor_params = [p for p in policy.parameters() if p.requires_grad]
        self.actor_opt = torch.optim.Adam(actor_params, lr=cfg.actor_lr)
        self.critic_opt = torch.optim.Adam(value.net.parameters(), lr=cfg.critic_lr)
        self.actor_frozen = False  # a warm start's first iterations fit the critic only

    def update(
        self, batch: Batch, generator: torch.Generator, rewards: np.ndarray | None = None
    ) -> dict[str, float]:
        cfg = self.cfg
        rewards = batch.rewards if rewards is None else rewards
        value_scale = 1.0 / (1.0 - cfg.gamma) if cfg.normalize_value_targets else 1.0
        adv, targets = advantages_and_targets(
            self.value, batch, rewards, cfg.gamma, cfg.lam, cfg.reward_range, value_scale
        )
        dev = device_of(self.value)
        obs = torch.as_tensor(batch.obs, device=dev)
        stats = {"value_target_mean": float(targets.mean())}
        if not self.actor_frozen:
            stats.update(self._update_actor(batch, adv, generator))
        stats["value_loss"] = fit_critic(
            self.value,
            self.critic_opt,
            obs,
            torch.as_tensor(targets, dtype=torch.float32, device=dev),
            cfg.epochs,
            cfg.minibatch_size,
            cfg.critic_weight_decay,
            generator,
            cfg.max_grad_norm,
            value_scale,
        )
        return stats

    def _update_actor(
        self, batch: Batch, adv: np.ndarray, generator: torch.Generator
    ) -> dict[str, float]:
        cfg = self.cfg
        keep = batch.stochastic
        if not keep.any():
            return {"stochastic_fraction": 0.0}
        a = adv[keep]
        if cfg.normalize_advantages:
            a = standardise(a, cfg.advantage_clip)
        dev = device_of(self.policy)
        obs = torch.as_tensor(batch.obs[keep], device=dev)
        actions = torch.as_tensor(batch.actions[keep], device=dev)
        with torch.no_grad():
            old_log_probs = self.policy.log_prob(obs, actions)
        data = PolicyBatch(
            obs, actions, old_log_probs, torch.as_tensor(a, dtype=torch.float32, device=dev)
        )
        logs: dict[str, list[float]] = {"policy_loss": [], "clip_fraction": [], "kl": []}
        logs.update(bound_loss=[], entropy=[])
        params = [p for p in self.policy.parameters() if p.requires_grad]
        per_epoch = -(-len(obs) // cfg.minibatch_size)
        for _ in range(cfg.epochs):
            order = torch.randperm(len(obs), generator=generator)
            for idx in order.split(cfg.minibatch_size):
                dist = self.policy.distribution(data.obs[idx])
                log_probs = dist.log_prob(data.actions[idx]).sum(-1)
                surrogate, clip_frac, kl = clipped_surrogate(
                    log_probs, data.old_log_probs[idx], data.advantages[idx], cfg.clip_ratio
                )
                bound = action_bound_loss(
                    dist.mean, self.policy.action_low, self.policy.action_high
                )
                entropy = dist.entropy().sum(-1).mean()
                loss = (
                    surrogate
                    + cfg.bound_loss_weight * bound
                    + cfg.actor_weight_decay * weight_l2(self.policy.mean_net)
                    - cfg.entropy_coef * entropy
                )
                self.actor_opt.zero_grad()
                loss.backward()
                if cfg.max_grad_norm:
                    nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                self.actor_opt.step()
                for name, v in (
                    ("policy_loss", surrogate),
                    ("clip_fraction", clip_frac),
                    ("kl", kl),
                    ("bound_loss", bound),
                    ("entropy", entropy),
                ):
                    logs[name].append(v.item())
        out = {k: float(np.mean(v)) for k, v in logs.items()}
        out["stochastic_fraction"] = float(keep.mean())
        if cfg.kl_target is not None:
            out["actor_lr"] = self._adapt_step_size(float(np.mean(logs["kl"][-per_epoch:])))
        return out

    def _adapt_step_size(self, kl: float) -> float:
        """The adaptive actor step size of the module docstring; returns the new one."""
        cfg = self.cfg
        group = self.actor_opt.param_groups[0]
        lr = group["lr"]
        if kl > 2.0 * cfg.kl_target:
            lr /= KL_LR_FACTOR
        elif kl < 0.5 * cfg.kl_target:
            lr *= KL_LR_FACTOR
        lr = min(max(lr, cfg.actor_lr / KL_LR_RANGE), cfg.actor_lr * KL_LR_RANGE)
        for g in self.actor_opt.param_groups:
            g["lr"] = lr
        return lr

    def networks(self) -> dict[str, nn.Module]:
        return {"policy": self.policy, "value": self.value}

    def extra_state(self) -> dict:
        return {}

    def load_extra_state(self, state: dict) -> None:
        pass

    def optimiser_states(self) -> dict:
        return {"actor": self.actor_opt.state_dict(), "critic": self.critic_opt.state_dict()}

    def load_optimiser_states(self, states: dict) -> None:
        self.actor_opt.load_state_dict(states["actor"])
        self.critic_opt.load_state_dict(states["critic"])
