"""Running mean/std observation normaliser (DeepMimic: std floor 0.02, frozen after N samples)."""

import torch
from torch import nn


class RunningNormaliser(nn.Module):
    """x ↦ (x - mean) / max(std, floor); statistics merged batch-wise (Chan et al.), kept in
    float64 buffers so they travel with the module's state_dict into checkpoints. The floor
    and the sample limit are buffers too: a copy loaded from a state_dict normalises exactly
    as the original does, whatever it was built with."""

    def __init__(self, size: int, std_floor: float = 0.02, max_samples: int = 1_000_000):
        super().__init__()
        self.register_buffer("std_floor", torch.tensor(float(std_floor), dtype=torch.float64))
        self.register_buffer("max_samples", torch.tensor(float(max_samples), dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(size, dtype=torch.float64))

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # state_dicts written before the floor and the limit were buffers: keep this module's
        for name in ("std_floor", "max_samples"):
            state_dict.setdefault(prefix + name, getattr(self, name).clone())
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    @property
    def std(self) -> torch.Tensor:
        if self.count < 2:
            return torch.ones_like(self.mean)
        return (self.m2 / self.count).sqrt().clamp_min(self.std_floor)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        if self.count >= self.max_samples or x.shape[0] == 0:
            return
        x = x.reshape(-1, self.mean.shape[0]).to(torch.float64)
        n = x.shape[0]
        batch_mean = x.mean(0)
        batch_m2 = ((x - batch_mean) ** 2).sum(0)
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean += delta * n / total
        self.m2 += batch_m2 + delta**2 * self.count * n / total
        self.count.fill_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.mean.to(x.dtype)) / self.std.to(x.dtype)).to(x.dtype)
