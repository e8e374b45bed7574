"""The discriminator update shared by AMP, GAIL and MILO: `steps` optimiser steps on the
method's loss over the mini-batches `draw` gives, and the mean of each logged term."""

import copy

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from mimic.learn.discriminator_update import classifier_accuracy, train_discriminator


def logistic(le: torch.Tensor, la: torch.Tensor) -> torch.Tensor:
    return F.softplus(-le).mean() + F.softplus(la).mean()


def test_it_takes_the_given_steps_and_returns_the_mean_of_each_term():
    torch.manual_seed(0)
    net = nn.Linear(3, 1)
    replay = copy.deepcopy(net)
    expert, agent = torch.randn(20, 3) + 1, torch.randn(20, 3) - 1
    g = torch.Generator().manual_seed(0)
    drawn = []

    def draw():
        e = expert[torch.randint(20, (8,), generator=g)]
        a = agent[torch.randint(20, (8,), generator=g)]
        drawn.append((e, a))
        return e, a

    def loss(le, la, xe, xa):
        total = logistic(le, la)
        return total, {"disc_loss": total, "draws": torch.tensor(float(len(drawn)))}

    opt = torch.optim.SGD(net.parameters(), lr=0.5)
    stats = train_discriminator(lambda x: net(x).squeeze(-1), opt, draw, loss, steps=5)
    assert list(stats) == ["disc_loss", "draws"] and len(drawn) == 5
    assert stats["draws"] == 3.0  # the mean of 1, ..., 5

    # the same steps by hand, on a copy of the starting weights
    replay_opt = torch.optim.SGD(replay.parameters(), lr=0.5)
    losses = []
    for e, a in drawn:
        total = logistic(replay(e).squeeze(-1), replay(a).squeeze(-1))
        replay_opt.zero_grad()
        total.backward()
        replay_opt.step()
        losses.append(total.item())
    assert stats["disc_loss"] == pytest.approx(np.mean(losses))
    for p, q in zip(net.parameters(), replay.parameters(), strict=True):
        torch.testing.assert_close(p, q)
    assert losses[-1] < losses[0]  # the steps did separate the two sets


def test_classifier_accuracy_is_the_mean_of_both_classes_accuracies():
    positive, negative = torch.tensor([1.0, -1.0]), torch.tensor([-1.0, -2.0, -3.0, 0.5])
    assert classifier_accuracy(positive, negative).item() == pytest.approx(0.5 * (0.5 + 0.75))
