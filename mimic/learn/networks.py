"""Gaussian MLP policy, MLP value function and discriminator (DeepMimic: 1024-512 ReLU)."""

from collections.abc import Sequence

import torch
from torch import nn

from mimic.learn.normaliser import RunningNormaliser

_ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh}


def mlp(sizes: list[int], activation: str = "relu") -> nn.Sequential:
    """Linear layers with `activation` between them (none after the last), Glorot-uniform
    weights and zero biases as in DeepMimic."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        linear = nn.Linear(n_in, n_out)
        nn.init.xavier_uniform_(linear.weight)
        nn.init.zeros_(linear.bias)
        layers.append(linear)
        if i < len(sizes) - 2:
            layers.append(_ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


def _per_dimension(value: float | Sequence[float], size: int) -> torch.Tensor:
    out = torch.as_tensor(value, dtype=torch.float32).expand(size).clone()
    if not bool((out > 0).all()):
        raise ValueError(f"expected positive values per action dimension, got {value}")
    return out


def device_of(module: nn.Module) -> torch.device:
    return next(module.parameters()).device


def weight_l2(module: nn.Module) -> torch.Tensor:
    """½ Σ‖W‖² over the weight matrices of every Linear layer (biases excluded)."""
    terms = [0.5 * m.weight.pow(2).sum() for m in module.modules() if isinstance(m, nn.Linear)]
    return torch.stack(terms).sum()


class GaussianPolicy(nn.Module):
    """π(a|s) = N(μ(norm(s)), diag σ²) in normalised action units; σ is a parameter that
    is trained only when `learn_std` (DeepMimic keeps it fixed). `init_std` and
    `init_output_scale` are one number for every action dimension or one per dimension."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: list[int],
        activation: str = "relu",
        init_std: float | Sequence[float] = 0.05,
        learn_std: bool = False,
        init_output_scale: float | Sequence[float] = 0.01,
        obs_norm: RunningNormaliser | None = None,
    ):
        super().__init__()
        self.obs_norm = obs_norm or RunningNormaliser(obs_dim)
        self.mean_net = mlp([obs_dim, *hidden, act_dim], activation)
        out = self.mean_net[-1]
        scale = _per_dimension(init_output_scale, act_dim)
        with torch.no_grad():  # row i of the mean layer drawn from U[-s_i, s_i]
            out.weight.uniform_(-1.0, 1.0).mul_(scale[:, None])
        log_std = _per_dimension(init_std, act_dim).log()
        self.log_std = nn.Parameter(log_std, requires_grad=learn_std)
        # the action box in the policy's units, for the bound loss
        self.register_buffer("action_low", torch.full((act_dim,), -1.0))
        self.register_buffer("action_high", torch.full((act_dim,), 1.0))

    def set_action_bounds(self, low, high) -> None:
        self.action_low.copy_(torch.as_tensor(low, dtype=torch.float32))
        self.action_high.copy_(torch.as_tensor(high, dtype=torch.float32))

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        mean = self.mean_net(self.obs_norm(obs))
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean))

    def mean_action(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mean_net(self.obs_norm(obs))

    def log_prob(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return self.distribution(obs).log_prob(act).sum(-1)


class ValueFunction(nn.Module):
    def __init__(
        self, obs_dim: int, hidden: list[int], activation: str, obs_norm: RunningNormaliser
    ):
        super().__init__()
        self.obs_norm = obs_norm  # shared with the policy: one set of statistics
        self.net = mlp([obs_dim, *hidden, 1], activation)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(self.obs_norm(obs)).squeeze(-1)


class Discriminator(nn.Module):
    """D(x): one logit per input row, x normalised by its own running statistics."""

    def __init__(self, in_dim: int, hidden: list[int], init_output_scale: float, norm_samples: int):
        super().__init__()
        self.in_norm = RunningNormaliser(in_dim, max_samples=norm_samples)
        self.trunk = mlp([in_dim, *hidden], "relu")
        self.trunk.append(nn.ReLU())
        self.logit = nn.Linear(hidden[-1], 1)
        nn.init.uniform_(self.logit.weight, -init_output_scale, init_output_scale)
        nn.init.zeros_(self.logit.bias)

    def forward_normalised(self, x_norm: torch.Tensor) -> torch.Tensor:
        return self.logit(self.trunk(x_norm)).squeeze(-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_normalised(self.in_norm(x))
