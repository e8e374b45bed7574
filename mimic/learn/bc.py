"""Behaviour cloning (docs/deepmimic-reference.md §13): maximum likelihood of the expert's actions,

    L_BC = -mean log π_θ(a_E | s_E)
         = mean Σ_j [ (a_j - μ_j(s))² / (2σ_j²) + log σ_j ] + const    (Gaussian π)

by minibatch Adam over the demonstrations; one iteration = `epochs_per_iter` passes.
"""

import numpy as np
import torch
from torch import nn

from mimic.learn.config import BCConfig
from mimic.learn.networks import GaussianPolicy, device_of, weight_l2


def gaussian_nll(policy: GaussianPolicy, obs: torch.Tensor, actions: torch.Tensor):
    return -policy.log_prob(obs, actions).mean()


class BehaviourCloning:
    info_keys: list[str] = []
    needs_rollouts = False

    def __init__(self, policy: GaussianPolicy, cfg: BCConfig, data: dict[str, np.ndarray]):
        """`data`: the demonstrations (obs, actions; mimic.learn.expert)."""
        self.policy, self.cfg = policy, cfg
        self.obs = torch.as_tensor(data["obs"], device=device_of(policy))
        self.actions = torch.as_tensor(data["actions"], device=device_of(policy))
        if self.obs.shape[1] != policy.obs_norm.mean.shape[0]:
            raise ValueError(
                f"expert observations have {self.obs.shape[1]} features, the env "
                f"{policy.obs_norm.mean.shape[0]}"
            )
        if self.actions.shape[1] != policy.log_std.shape[0]:
            raise ValueError(
                f"expert actions have {self.actions.shape[1]} dims, the env "
                f"{policy.log_std.shape[0]}"
            )
        policy.obs_norm.update(self.obs)
        params = [p for p in policy.parameters() if p.requires_grad]
        self.opt = torch.optim.Adam(params, lr=cfg.lr)

    def update(self, batch: None, generator: torch.Generator) -> dict[str, float]:
        cfg = self.cfg
        nll = []
        for _ in range(cfg.epochs_per_iter):
            order = torch.randperm(len(self.obs), generator=generator)
            for idx in order.split(cfg.batch_size):
                loss = gaussian_nll(self.policy, self.obs[idx], self.actions[idx])
                if cfg.weight_decay:
                    loss = loss + cfg.weight_decay * weight_l2(self.policy.mean_net)
                self.opt.zero_grad()
                loss.backward()
                self.opt.step()
                nll.append(loss.item())
        with torch.no_grad():
            mse = (self.policy.mean_action(self.obs) - self.actions).pow(2).mean().item()
        return {
            "samples": float(len(self.obs) * cfg.epochs_per_iter),
            "bc_nll": float(np.mean(nll)),
            "bc_action_mse": mse,
            "bc_std_mean": self.policy.log_std.detach().exp().mean().item(),
        }

    def networks(self) -> dict[str, nn.Module]:
        return {"policy": self.policy}

    def optimiser_states(self) -> dict:
        return {"policy": self.opt.state_dict()}

    def load_optimiser_states(self, states: dict) -> None:
        self.opt.load_state_dict(states["policy"])

    def extra_state(self) -> dict:
        return {}

    def load_extra_state(self, state: dict) -> None:
        pass
