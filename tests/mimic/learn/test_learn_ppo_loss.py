import math

import numpy as np
import pytest
import torch

from mimic.learn.normaliser import RunningNormaliser
from mimic.learn.ppo import action_bound_loss, clipped_surrogate, standardise


def pytest_approx(x):
    return pytest.approx(x, rel=1e-6, abs=1e-7)


def test_clipped_surrogate_takes_the_pessimistic_term():
    old = torch.zeros(4)
    # ratios 1.5, 1.5, 0.5, 1.0 with advantages +1, -1, -1, +2, ε = 0.2
    new = torch.log(torch.tensor([1.5, 1.5, 0.5, 1.0]))
    adv = torch.tensor([1.0, -1.0, -1.0, 2.0])
    loss, clip_frac, kl = clipped_surrogate(new, old, adv, 0.2)
    # min(1.5, 1.2)=1.2; min(-1.5, -1.2)=-1.5; min(-0.5, -0.8)=-0.8; 2
    assert loss.item() == pytest_approx(-(1.2 - 1.5 - 0.8 + 2.0) / 4)
    assert clip_frac.item() == 0.75
    expected_kl = np.mean([r - 1 - math.log(r) for r in (1.5, 1.5, 0.5, 1.0)])
    assert kl.item() == pytest_approx(expected_kl)


def test_clipped_ratio_has_no_gradient_beyond_the_clip():
    new = torch.log(torch.tensor([1.5])).requires_grad_(True)
    loss, _, _ = clipped_surrogate(new, torch.zeros(1), torch.tensor([1.0]), 0.2)
    loss.backward()
    assert new.grad.item() == 0.0  # positive advantage, ratio above 1+ε: clipped, flat
    new2 = torch.log(torch.tensor([1.1])).requires_grad_(True)
    loss, _, _ = clipped_surrogate(new2, torch.zeros(1), torch.tensor([1.0]), 0.2)
    loss.backward()
    assert new2.grad.item() == pytest_approx(-1.1)  # d(-ρA)/d log ρ = -ρA


def test_bound_loss_only_outside_the_box():
    low, high = torch.tensor([-1.0, -2.0]), torch.tensor([1.0, 2.0])
    inside = torch.tensor([[0.9, -1.9]])
    assert action_bound_loss(inside, low, high).item() == 0.0
    outside = torch.tensor([[1.5, -3.0], [0.0, 0.0]])
    # row 1: ½(0.5² + 1²) = 0.625; row 2: 0 → mean 0.3125
    assert action_bound_loss(outside, low, high).item() == pytest_approx(0.3125)


def test_advantages_standardised_then_clipped():
    adv = np.concatenate([np.zeros(99), [100.0]])
    out = standardise(adv, 4.0)
    assert out.max() == 4.0
    assert abs(np.mean(standardise(np.arange(10.0), None))) < 1e-12


def test_running_normaliser_matches_batch_statistics():
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, size=(1000, 3))
    norm = RunningNormaliser(3, std_floor=0.02)
    for chunk in np.array_split(x, 7):
        norm.update(torch.as_tensor(chunk))
    np.testing.assert_allclose(norm.mean.numpy(), x.mean(0), rtol=1e-10)
    np.testing.assert_allclose(norm.std.numpy(), x.std(0), rtol=1e-10)
    const = RunningNormaliser(1, std_floor=0.02, max_samples=10)
    const.update(torch.ones(10, 1))
    assert const.std.item() == 0.02  # floor: a constant feature is not blown up
    const.update(torch.full((10, 1), 5.0))
    assert const.mean.item() == 1.0  # frozen after max_samples
