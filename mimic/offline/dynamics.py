"""The dynamics ensemble (docs/offline/README.md §3): N DenseNet-style MLPs predicting Δs.

Each model maps normalised (s, a) to the normalised change of state,

    x = [(s − μ_s)/σ_s, (a − μ_a)/σ_a],   y = ((s' − s) − μ_Δ)/σ_Δ,
    h_1 = ReLU(W_1 x),  h_i = ReLU(W_i [x, h_1, …, h_{i−1}]),  ŷ = W_out [x, h_1, …, h_L],

trained by Adam on the mean squared error of ŷ (Table 6.2: hidden 4×512, lr 1e-4, eps 1e-4,
batch 128). Every member starts from its own random initialisation and sees the minibatches in
its own order; the statistics μ, σ are the training split's and shared. Prediction:
ŝ' = s + μ_Δ + σ_Δ·ŷ. Replay error (Fig. 6.7): a logged trajectory's actions rolled through a
model from its first state, ‖s_t − ŝ_t‖₂ and ‖s_t − ŝ_t‖₂ / ‖s_t‖₂ per step.
"""

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from mimic.learn.checkpoint import load_checkpoint, save_checkpoint

KIND = "dynamics"
STD_FLOOR = 1e-6


class DenseMLP(nn.Module):
    """Every hidden layer sees the input and all earlier hidden layers' outputs."""

    def __init__(self, in_dim: int, out_dim: int, hidden: list[int]):
        super().__init__()
        self.layers = nn.ModuleList()
        width = in_dim
        for h in hidden:
            self.layers.append(nn.Linear(width, h))
            width += h
        self.out = nn.Linear(width, out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        features = x
        for layer in self.layers:
            features = torch.cat([features, torch.relu(layer(features))], dim=-1)
        return self.out(features)


class Ensemble(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int], size: int):
        super().__init__()
        self.obs_dim, self.act_dim, self.hidden = obs_dim, act_dim, list(hidden)
        self.members = nn.ModuleList(
            DenseMLP(obs_dim + act_dim, obs_dim, hidden) for _ in range(size)
        )
        for name, dim in (("s", obs_dim), ("a", act_dim), ("d", obs_dim)):
            self.register_buffer(f"mean_{name}", torch.zeros(dim))
            self.register_buffer(f"std_{name}", torch.ones(dim))

    def __len__(self) -> int:
        return len(self.members)

    def set_statistics(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> None:
        for name, x in (("s", obs), ("a", actions), ("d", next_obs - obs)):
            x = torch.as_tensor(x, dtype=torch.float64)
            getattr(self, f"mean_{name}").copy_(x.mean(0))
            getattr(self, f"std_{name}").copy_(x.std(0).clamp_min(STD_FLOOR))

    def inputs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return torch.cat(
            [(obs - self.mean_s) / self.std_s, (actions - self.mean_a) / self.std_a], dim=-1
        )

    def targets(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        return (next_obs - obs - self.mean_d) / self.std_d

    def predict_normalised(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """ŷ of every member: (N, B, S)."""
        x = self.inputs(obs, actions)
        return torch.stack([m(x) for m in self.members])

    def next_state(self, obs: torch.Tensor, actions: torch.Tensor, member: int) -> torch.Tensor:
        y = self.members[member](self.inputs(obs, actions))
        return obs + self.mean_d + self.std_d * y

    # -- files ---------------------------------------------------------------------------
    def save(self, path: Path, extra: dict[str, Any] | None = None) -> None:
        payload = {
            "kind": KIND,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "hidden": self.hidden,
            "size": len(self),
            "networks": {"ensemble": self.state_dict()},
            **(extra or {}),
        }
        save_checkpoint(path, payload)

    @classmethod
    def load(cls, path: str | Path) -> tuple["Ensemble", dict[str, Any]]:
        state = load_checkpoint(path)
        if state.get("kind") != KIND:
            raise ValueError(f"{path}: a {state.get('kind')!r} file, not a dynamics ensemble")
        ens = cls(state["obs_dim"], state["act_dim"], state["hidden"], state["size"])
        ens.load_state_dict(state["networks"]["ensemble"])
        ens.eval()
        return ens, state


@torch.no_grad()
def disagreement(ensemble: Ensemble, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """b(s, a) = max_{i,j} ‖P̂_i(s, a) − P̂_j(s, a)‖₂ (docs/offline/README.md §5), measured in the
    normalised Δs units the models predict (raw units would let the velocities dominate)."""
    y = ensemble.predict_normalised(obs, actions)  # (N, B, S)
    diff = (y[:, None] - y[None]).norm(dim=-1)  # (N, N, B)
    return diff.flatten(0, 1).max(dim=0).values


class EnsembleTrainer:
    """Minibatch Adam for every member; one call of `epoch()` is one pass over the data."""

    def __init__(self, ensemble: Ensemble, lr: float, eps: float, batch_size: int, seed: int):
        self.ensemble, self.batch_size = ensemble, batch_size
        self.opts = [torch.optim.Adam(m.parameters(), lr=lr, eps=eps) for m in ensemble.members]
        self.generator = torch.Generator().manual_seed(seed)

    def epoch(self, x: torch.Tensor, y: torch.Tensor) -> list[float]:
        losses = []
        for member, opt in zip(self.ensemble.members, self.opts, strict=True):
            order = torch.randperm(len(x), generator=self.generator)
            total, count = 0.0, 0
            for idx in order.split(self.batch_size):
                loss = (member(x[idx]) - y[idx]).pow(2).mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += loss.item() * len(idx)
                count += len(idx)
            losses.append(total / count)
        return losses

    @torch.no_grad()
    def loss(self, x: torch.Tensor, y: torch.Tensor) -> list[float]:
        return [(m(x) - y).pow(2).mean().item() for m in self.ensemble.members]

    def state(self) -> dict[str, Any]:
        return {
            "opts": [o.state_dict() for o in self.opts],
            "generator": self.generator.get_state(),
        }

    def load_state(self, state: dict[str, Any]) -> None:
        for o, s in zip(self.opts, state["opts"], strict=True):
            o.load_state_dict(s)
        self.generator.set_state(state["generator"])


@torch.no_grad()
def replay_error(
    ensemble: Ensemble, trajectories: list[tuple[np.ndarray, np.ndarray]], steps: int
) -> dict[str, list[float]]:
    """Mean absolute and relative ℓ2 error per step of open-loop replays (Fig. 6.7), over
    trajectories and members; step t averages the trajectories that are that long."""
    abs_sum, rel_sum, count = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    for obs, actions in trajectories:
        n = min(steps, len(actions))
        s_true = torch.as_tensor(obs[1 : n + 1], dtype=torch.float32)
        acts = torch.as_tensor(actions[:n], dtype=torch.float32)
        for member in range(len(ensemble)):
            s = torch.as_tensor(obs[:1], dtype=torch.float32)
            err = np.empty(n)
            norm = s_true.norm(dim=-1).numpy()
            for t in range(n):
                s = ensemble.next_state(s, acts[t : t + 1], member)
                err[t] = (s[0] - s_true[t]).norm().item()
            abs_sum[:n] += err
            rel_sum[:n] += err / np.maximum(norm, 1e-12)
            count[:n] += 1
    keep = count > 0
    return {
        "absolute": (abs_sum[keep] / count[keep]).tolist(),
        "relative": (rel_sum[keep] / count[keep]).tolist(),
    }


def fit_ensemble(
    ensemble: Ensemble,
    trainer: EnsembleTrainer,
    train: dict[str, np.ndarray],
    val: dict[str, np.ndarray],
    epochs: range,
    on_epoch: Callable[[int, dict[str, float]], bool] = lambda *_: False,
) -> None:
    """Epochs `epochs` of training; `on_epoch(epoch, row)` returning True stops early."""

    def tensors(d):
        obs, act, nxt = (torch.as_tensor(d[k], dtype=torch.float32)
                         for k in ("obs", "actions", "next_obs"))  # fmt: skip
        return ensemble.inputs(obs, act), ensemble.targets(obs, nxt)

    x_train, y_train = tensors(train)
    x_val, y_val = tensors(val)
    for epoch in epochs:
        train_losses = trainer.epoch(x_train, y_train)
        val_losses = trainer.loss(x_val, y_val)
        row = {"train_loss": float(np.mean(train_losses)), "val_loss": float(np.mean(val_losses))}
        for i, (a, b) in enumerate(zip(train_losses, val_losses, strict=True)):
            row[f"train_loss/{i}"], row[f"val_loss/{i}"] = a, b
        if on_epoch(epoch, row):
            return
