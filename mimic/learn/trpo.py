"""Natural policy gradient and TRPO (docs/deepmimic-reference.md §13).

Maximise the linearised surrogate g·Δθ subject to the quadratic trust region
½·Δθᵀ F Δθ ≤ δ, F the Fisher information of π at θ_k (the Hessian of the mean KL):

    x  = F⁻¹ g                      conjugate gradient, F·v by double backprop of the KL
    Δθ = sqrt(2δ / xᵀ F x) · x      the largest step on the trust-region boundary

NPG takes Δθ. TRPO backtracks Δθ·c^j (j = 0, 1, ...) until the exact mean KL(π_k‖π_θ)
is ≤ δ and the surrogate L(θ) = mean ρ·Â improves; if none does, θ stays at θ_k.
"""

from collections.abc import Callable

import numpy as np
import torch
from torch import nn
from torch.distributions import kl_divergence
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from mimic.learn.config import TRPOConfig
from mimic.learn.critic import advantages_and_targets, fit_critic
from mimic.learn.networks import GaussianPolicy, ValueFunction, device_of
from mimic.learn.rollout import Batch


def conjugate_gradient(
    matvec: Callable[[torch.Tensor], torch.Tensor],
    b: torch.Tensor,
    iters: int,
    tol: float = 1e-10,
) -> torch.Tensor:
    """Approximately solve A x = b for symmetric positive-definite A given only x ↦ A x."""
    x = torch.zeros_like(b)
    r = b.clone()  # residual b - A x
    p = r.clone()  # search direction, A-conjugate to the previous ones
    rr = r @ r
    for _ in range(iters):
        if rr < tol:
            break
        ap = matvec(p)
        alpha = rr / (p @ ap)
        x = x + alpha * p
        r = r - alpha * ap
        rr_new = r @ r
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x


class TRPO:
    info_keys: list[str] = []
    needs_rollouts = True

    def __init__(self, policy: GaussianPolicy, value: ValueFunction, cfg: TRPOConfig):
        self.policy, self.value, self.cfg = policy, value, cfg
        self.params = [p for p in policy.parameters() if p.requires_grad]
        self.critic_opt = torch.optim.Adam(value.net.parameters(), lr=cfg.critic_lr)

    def _mean_kl(self, obs: torch.Tensor, old: torch.distributions.Normal) -> torch.Tensor:
        return kl_divergence(old, self.policy.distribution(obs)).sum(-1).mean()

    def _surrogate(self, obs, actions, old_log_probs, adv) -> torch.Tensor:
        return ((self.policy.log_prob(obs, actions) - old_log_probs).exp() * adv).mean()

    def fisher_vector_product(
        self, obs: torch.Tensor, old: torch.distributions.Normal
    ) -> Callable[[torch.Tensor], torch.Tensor]:
        """v ↦ (F + damping·I) v, with F v = ∇_θ (∇_θ KL · v) at θ = θ_k."""
        kl = self._mean_kl(obs, old)
        grad_kl = parameters_to_vector(torch.autograd.grad(kl, self.params, create_graph=True))

        def fvp(v: torch.Tensor) -> torch.Tensor:
            hv = torch.autograd.grad(grad_kl @ v, self.params, retain_graph=True)
            return parameters_to_vector(hv) + self.cfg.cg_damping * v

        return fvp

    def policy_step(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        adv: torch.Tensor,
    ) -> dict[str, float]:
        cfg = self.cfg
        with torch.no_grad():
            d = self.policy.distribution(obs)
            old = torch.distributions.Normal(d.mean.clone(), d.stddev.clone())
            old_log_probs = old.log_prob(actions).sum(-1)
        surrogate = self._surrogate(obs, actions, old_log_probs, adv)
        g = parameters_to_vector(torch.autograd.grad(surrogate, self.params))
        fvp = self.fisher_vector_product(obs, old)
        x = conjugate_gradient(fvp, g, cfg.cg_iters)
        xfx = (x @ fvp(x)).clamp_min(1e-12)
        full_step = torch.sqrt(2 * cfg.max_kl / xfx) * x
        theta_old = parameters_to_vector(self.params).detach()
        base = surrogate.item()
        if cfg.name == "npg":
            vector_to_parameters(theta_old + full_step, self.params)
            accepted, fraction = True, 1.0
        else:
            accepted, fraction = False, 0.0
            for j in range(cfg.backtrack_iters):
                frac = cfg.backtrack_coef**j
                vector_to_parameters(theta_old + frac * full_step, self.params)
                with torch.no_grad():
                    kl = self._mean_kl(obs, old).item()
                    gain = self._surrogate(obs, actions, old_log_probs, adv).item() - base
                if kl <= cfg.max_kl and gain > 0:
                    accepted, fraction = True, frac
                    break
            if not accepted:
                vector_to_parameters(theta_old, self.params)
        with torch.no_grad():
            kl = self._mean_kl(obs, old).item()
            gain = self._surrogate(obs, actions, old_log_probs, adv).item() - base
            entropy = self.policy.distribution(obs).entropy().sum(-1).mean().item()
        return {
            "kl": kl,
            "surrogate_gain": gain,
            "step_fraction": fraction,
            "step_accepted": float(accepted),
            "entropy": entropy,
        }

    def update(
        self, batch: Batch, generator: torch.Generator, rewards: np.ndarray | None = None
    ) -> dict[str, float]:
        cfg = self.cfg
        rewards = batch.rewards if rewards is None else rewards
        adv, targets = advantages_and_targets(
            self.value, batch, rewards, cfg.gamma, cfg.lam, cfg.reward_range
        )
        keep = batch.stochastic
        a = adv[keep]
        if cfg.normalize_advantages:
            a = (a - a.mean()) / (a.std() + 1e-8)
        dev = device_of(self.policy)
        stats = self.policy_step(
            torch.as_tensor(batch.obs[keep], device=dev),
            torch.as_tensor(batch.actions[keep], device=dev),
            torch.as_tensor(a, dtype=torch.float32, device=dev),
        )
        stats["value_loss"] = fit_critic(
            self.value,
            self.critic_opt,
            torch.as_tensor(batch.obs, device=dev),
            torch.as_tensor(targets, dtype=torch.float32, device=dev),
            cfg.critic_epochs,
            cfg.minibatch_size,
            cfg.critic_weight_decay,
            generator,
        )
        return stats

    def networks(self) -> dict[str, nn.Module]:
        return {"policy": self.policy, "value": self.value}

    def optimiser_states(self) -> dict:
        return {"critic": self.critic_opt.state_dict()}

    def load_optimiser_states(self, states: dict) -> None:
        self.critic_opt.load_state_dict(states["critic"])

    def extra_state(self) -> dict:
        return {}

    def load_extra_state(self, state: dict) -> None:
        pass
