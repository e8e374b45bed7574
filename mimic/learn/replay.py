"""Fixed-size sample buffers for the discriminators (AMP: 100 000 expert + 100 000 agent).

Append until full, then overwrite uniformly random slots (docs/deepmimic-reference.md §9);
sampling is uniform over the filled part. All randomness comes from the caller's torch generator.
"""

import numpy as np
import torch


class ReplayBuffer:
    def __init__(self, capacity: int, dim: int):
        self.capacity = capacity
        self.data = torch.zeros(capacity, dim)
        self.size = 0

    def add(self, x: np.ndarray | torch.Tensor, generator: torch.Generator) -> None:
        x = torch.as_tensor(x, dtype=torch.float32)[-self.capacity :]
        free = min(self.capacity - self.size, len(x))
        self.data[self.size : self.size + free] = x[:free]
        self.size += free
        rest = x[free:]
        if len(rest):
            slots = torch.randint(0, self.capacity, (len(rest),), generator=generator)
            self.data[slots] = rest

    def sample(self, n: int, generator: torch.Generator) -> torch.Tensor:
        if self.size == 0:
            raise RuntimeError("sampling from an empty replay buffer")
        return self.data[torch.randint(0, self.size, (n,), generator=generator)]

    def state(self) -> dict:
        return {"data": self.data[: self.size].clone(), "size": self.size}

    def load_state(self, state: dict) -> None:
        size = int(state["size"])
        if size > self.capacity or state["data"].shape[1:] != self.data.shape[1:]:
            raise ValueError(
                f"replay state {tuple(state['data'].shape)} does not fit buffer "
                f"{tuple(self.data.shape)}"
            )
        self.data.zero_()
        self.data[:size] = state["data"]
        self.size = size
