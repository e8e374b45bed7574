"""The cost function f of MILO's inner maximisation (docs/offline/README.md §5) on (s, s') pairs.

Features (eq. 6.1): x = [norm(s), norm(s')], normalised by the statistics of the behaviour
dataset's observations: they span both the expert's states and the policy's (the expert set's
own spread is near zero in some numbers, which would blow those up for every other state).

(a) RFF / MMD. The RBF kernel k(x, y) = exp(−‖x − y‖² / (2σ²)) is approximated by random
    Fourier features φ(x) = sqrt(2/D)·cos(Wx + b), W ~ N(0, σ⁻²·I), b ~ U[0, 2π), so that
    φ(x)ᵀφ(y) ≈ k(x, y). With f(x) = wᵀφ(x) the objective (eq. 4.4)
        max_w  wᵀ(E_π[φ] − E_e[φ]) − ½‖w‖²
    is concave in w with its maximum where the gradient vanishes:
        w* = E_π[φ] − E_e[φ]                                  (the MMD witness)
    and f(x) = w*ᵀφ(x) is then high on the policy's transitions and low on the expert's.
(b) Neural. A logistic MLP D(x) separating policy (label 1) from expert (label 0) transitions,
    with a gradient penalty on expert samples; f(x) = softplus(D(x)) = −log(1 − sigmoid(D)).
"""

import numpy as np
import torch
from torch.nn import functional as F

from mimic.learn.discriminator_update import (
    classifier_accuracy,
    input_gradient_penalty,
    train_discriminator,
)
from mimic.learn.networks import mlp


class TransitionFeatures:
    """x = [(s − μ)/σ, (s' − μ)/σ] with the mean and std of the observations given."""

    def __init__(self, obs: np.ndarray, std_floor: float = 1e-2):
        self.mean = obs.mean(0).astype(np.float32)
        self.std = np.maximum(obs.std(0), std_floor).astype(np.float32)

    def __call__(self, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return np.concatenate([(obs - self.mean) / self.std, (next_obs - self.mean) / self.std], -1)


class RandomFourierFeatures:
    def __init__(self, dim: int, features: int, bandwidth: float, seed: int):
        g = np.random.default_rng(seed)
        self.w = g.standard_normal((dim, features)) / bandwidth
        self.b = g.uniform(0, 2 * np.pi, features)
        self.scale = np.sqrt(2.0 / features)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.scale * np.cos(np.asarray(x, dtype=np.float64) @ self.w + self.b)


def rbf_kernel(x: np.ndarray, y: np.ndarray, bandwidth: float) -> np.ndarray:
    d2 = ((x[:, None, :] - y[None, :, :]) ** 2).sum(-1)
    return np.exp(-d2 / (2 * bandwidth**2))


def median_bandwidth(x: np.ndarray, samples: int = 1000, seed: int = 0) -> float:
    """The median pairwise distance of (a sample of) x: a common RBF bandwidth choice."""
    g = np.random.default_rng(seed)
    idx = g.choice(len(x), size=min(samples, len(x)), replace=False)
    sub = x[idx]
    d = np.sqrt(((sub[:, None] - sub[None]) ** 2).sum(-1))
    d = d[np.triu_indices(len(sub), 1)]
    return float(np.median(d)) if len(d) and np.median(d) > 0 else 1.0


def mmd_objective(w: np.ndarray, phi_policy: np.ndarray, phi_expert: np.ndarray) -> float:
    """Eq. 4.4 without the constant terms: wᵀ(E_π φ − E_e φ) − ½‖w‖²."""
    return float(w @ (phi_policy.mean(0) - phi_expert.mean(0)) - 0.5 * w @ w)


class RFFCost:
    """f_k(x) = w_kᵀφ(x), w_k the closed-form witness of the current policy's samples."""

    def __init__(self, expert_x: np.ndarray, features: int, bandwidth: float | None, seed: int):
        self.bandwidth = bandwidth or median_bandwidth(expert_x, seed=seed)
        self.phi = RandomFourierFeatures(expert_x.shape[1], features, self.bandwidth, seed)
        self.expert_mean = self.phi(expert_x).mean(0)
        self.w = np.zeros(features)

    def update(self, policy_x: np.ndarray) -> dict[str, float]:
        self.w = self.phi(policy_x).mean(0) - self.expert_mean  # w* of eq. 4.4
        return {"mmd2": float(self.w @ self.w), "rff_bandwidth": self.bandwidth}

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.phi(x) @ self.w

    def state(self) -> dict:
        return {"w": self.w}

    def load_state(self, state: dict) -> None:
        self.w = np.asarray(state["w"])


class NeuralCost:
    """f(x) = softplus(D(x)), D trained each iteration to tell policy (1) from expert (0)."""

    def __init__(self, expert_x: np.ndarray, hidden: list[int], lr: float, steps: int,
                 batch_size: int, grad_penalty: float, seed: int):  # fmt: skip
        torch.manual_seed(seed)
        self.net = mlp([expert_x.shape[1], *hidden, 1], "relu")
        self.opt = torch.optim.Adam(self.net.parameters(), lr=lr)
        self.expert = torch.as_tensor(expert_x, dtype=torch.float32)
        self.steps, self.batch, self.gp = steps, batch_size, grad_penalty
        self.generator = torch.Generator().manual_seed(seed)

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)

    def loss(
        self, le: torch.Tensor, la: torch.Tensor, xe: torch.Tensor, xa: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Logistic loss, policy labelled 1 and expert 0, plus the expert gradient penalty;
        the logged loss is the whole of it."""
        loss = F.binary_cross_entropy_with_logits(la, torch.ones_like(la)) + \
            F.binary_cross_entropy_with_logits(le, torch.zeros_like(le))  # fmt: skip
        if self.gp:
            loss = loss + self.gp * input_gradient_penalty(le, xe)
        return loss, {"disc_loss": loss, "disc_accuracy": classifier_accuracy(la, le)}

    def update(self, policy_x: np.ndarray) -> dict[str, float]:
        agent = torch.as_tensor(policy_x, dtype=torch.float32)

        def draw() -> tuple[torch.Tensor, torch.Tensor]:
            ia = torch.randint(len(agent), (self.batch,), generator=self.generator)
            ie = torch.randint(len(self.expert), (self.batch,), generator=self.generator)
            return self.expert[ie].requires_grad_(True), agent[ia]  # the penalty's ∇_x

        return train_discriminator(self.logits, self.opt, draw, self.loss, self.steps)

    @torch.no_grad()
    def __call__(self, x: np.ndarray) -> np.ndarray:
        return F.softplus(self.logits(torch.as_tensor(x, dtype=torch.float32))).numpy()

    def state(self) -> dict:
        return {"net": self.net.state_dict(), "opt": self.opt.state_dict()}

    def load_state(self, state: dict) -> None:
        self.net.load_state_dict(state["net"])
        self.opt.load_state_dict(state["opt"])
