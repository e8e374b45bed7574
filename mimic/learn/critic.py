"""The critic's part, shared by PPO and TRPO: TD(λ) targets and advantages from a batch,
and regression of V onto the targets (thesis eq. 1.4: min ½·mean (y - V(s))²).

With a value scale c ≠ 1 the network learns V/c: predictions are multiplied by c and the
regression targets divided by it. c = 1/(1 − γ) keeps the network's targets in the reward's
own range whatever γ (a fixed normalisation, so resuming needs no running statistics).
"""

import numpy as np
import torch
from torch import nn

from mimic.learn.gae import gae_advantages
from mimic.learn.networks import ValueFunction, device_of, weight_l2
from mimic.learn.rollout import Batch


@torch.no_grad()
def _values(value: ValueFunction, obs: np.ndarray, chunk: int = 8192) -> np.ndarray:
    x = torch.as_tensor(obs, device=device_of(value))
    return torch.cat([value(x[i : i + chunk]) for i in range(0, len(x), chunk)]).cpu().numpy()


def advantages_and_targets(
    value: ValueFunction,
    batch: Batch,
    rewards: np.ndarray,
    gamma: float,
    lam: float,
    reward_range: tuple[float, float] | None = None,
    value_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(Â, R(λ)) for `rewards` (the env's, or a learned reward) over the batch's steps."""
    v = value_scale * _values(value, batch.obs)
    next_v = value_scale * _values(value, batch.next_obs)
    adv, targets = gae_advantages(
        rewards, v, next_v, batch.terminated, batch.episode_end, gamma, lam
    )
    if reward_range is not None:
        # rewards bounded in [lo, hi] bound every discounted return by [lo, hi]/(1 - γ)
        lo, hi = reward_range
        targets = np.clip(targets, lo / (1 - gamma), hi / (1 - gamma))
    return adv, targets


def fit_critic(
    value: ValueFunction,
    optimiser: torch.optim.Optimizer,
    obs: torch.Tensor,
    targets: torch.Tensor,
    epochs: int,
    minibatch_size: int,
    weight_decay: float,
    generator: torch.Generator,
    max_grad_norm: float | None = None,
    value_scale: float = 1.0,
) -> float:
    """Minibatch Adam steps on ½·(R/c - V(s))² (+ weight decay); the mean loss over steps."""
    targets = targets / value_scale
    losses = []
    for _ in range(epochs):
        order = torch.randperm(len(obs), generator=generator)
        for idx in order.split(minibatch_size):
            loss = 0.5 * (targets[idx] - value(obs[idx])).pow(2).mean()
            if weight_decay:
                loss = loss + weight_decay * weight_l2(value.net)
            optimiser.zero_grad()
            loss.backward()
            if max_grad_norm:
                nn.utils.clip_grad_norm_(value.parameters(), max_grad_norm)
            optimiser.step()
            losses.append(loss.item())
    return float(np.mean(losses)) if losses else float("nan")
