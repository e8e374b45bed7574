"""The discriminator update that AMP, GAIL/GAIfO and MILO's neural cost share.

Each of the `steps` steps is one optimiser step on the method's loss over fresh mini-batches:

    x_e, x_a  = draw()                       expert and agent mini-batches (the method's RNG)
    l_e, l_a  = D(x_e), D(x_a)               one logit per row
    L, terms  = loss(l_e, l_a, x_e, x_a)     the method's loss and its named, logged terms
    θ_D      ← optimiser step on ∇_θ L

and the update returns the mean over the steps of each term. The methods differ only in
`draw` and `loss`: LSGAN (AMP), cross-entropy (GAIL), logistic with a gradient penalty (MILO).
A loss is a function of the logits and inputs, and of D's weights where it regularises them.
"""

from collections.abc import Callable

import numpy as np
import torch

Logits = Callable[[torch.Tensor], torch.Tensor]
Draw = Callable[[], tuple[torch.Tensor, torch.Tensor]]
Loss = Callable[
    [torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor],
    tuple[torch.Tensor, dict[str, torch.Tensor]],
]


def classifier_accuracy(positive: torch.Tensor, negative: torch.Tensor) -> torch.Tensor:
    """Balanced accuracy of the logits' signs: `positive` rows should be > 0, `negative` < 0."""
    return 0.5 * ((positive > 0).float().mean() + (negative < 0).float().mean())


def input_gradient_penalty(logits: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """½·mean ‖∇_x D(x)‖² for logits = D(x) of an x that requires grad; differentiable
    w.r.t. D's weights."""
    (grad,) = torch.autograd.grad(logits.sum(), x, create_graph=True)
    return 0.5 * grad.pow(2).sum(-1).mean()


def train_discriminator(
    disc: Logits, opt: torch.optim.Optimizer, draw: Draw, loss: Loss, steps: int
) -> dict[str, float]:
    """`steps` steps of `opt` on `loss` (module docstring); the mean of each term over them."""
    logs: dict[str, list[float]] = {}
    for _ in range(steps):
        x_e, x_a = draw()
        total, terms = loss(disc(x_e), disc(x_a), x_e, x_a)
        opt.zero_grad()
        total.backward()
        opt.step()
        for k, v in terms.items():
            logs.setdefault(k, []).append(v.item())
    return {k: float(np.mean(v)) for k, v in logs.items()}
