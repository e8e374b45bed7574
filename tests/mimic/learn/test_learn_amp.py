import numpy as np
import pytest
import torch

from mimic.learn.amp import gradient_penalty, lsgan_loss, style_reward
from mimic.learn.config import TrainConfig
from mimic.learn.gail import cross_entropy_loss, gail_reward
from mimic.learn.networks import Discriminator
from mimic.learn.replay import ReplayBuffer
from mimic.learn.rollout import Batch
from mimic.learn.train import train
from mimic.runs.rundir import RunDir


def test_gradient_penalty_against_finite_differences():
    torch.manual_seed(0)
    disc = Discriminator(6, [16, 8], init_output_scale=1.0, norm_samples=0).double()
    x = torch.randn(5, 6, dtype=torch.float64)
    eps = 1e-6
    grads = np.zeros((5, 6))
    with torch.no_grad():
        for i in range(6):
            step = torch.zeros(6, dtype=torch.float64)
            step[i] = eps
            up = disc.forward_normalised(x + step)
            down = disc.forward_normalised(x - step)
            grads[:, i] = ((up - down) / (2 * eps)).numpy()
    expected = 0.5 * (grads**2).sum(1).mean()
    assert gradient_penalty(disc, x).item() == pytest.approx(expected, rel=1e-6)


def test_gradient_penalty_is_differentiable_in_the_weights():
    disc = Discriminator(4, [8], 1.0, 0)
    gp = gradient_penalty(disc, torch.randn(3, 4))
    gp.backward()
    assert disc.trunk[0].weight.grad.abs().sum() > 0


def test_style_reward_formula():
    d = torch.tensor([1.0, 0.0, -1.0, 3.0, -5.0])
    # 2·max(0, 1 - ¼(d-1)²): d=1 → 2; d=0 → 1.5; d=-1 → 0; d=3 → 0; d=-5 → 0
    torch.testing.assert_close(style_reward(d, 2.0), torch.tensor([2.0, 1.5, 0.0, 0.0, 0.0]))


def test_lsgan_loss_is_zero_at_the_targets():
    assert lsgan_loss(torch.ones(3), -torch.ones(3)).item() == 0.0
    # expert at 0, agent at 0: ½(½·1 + ½·1) = 0.5
    assert lsgan_loss(torch.zeros(3), torch.zeros(3)).item() == pytest.approx(0.5)


def test_gail_loss_and_reward():
    logit = torch.tensor([0.0, 2.0])
    torch.testing.assert_close(gail_reward(logit), -torch.log(1 - torch.sigmoid(logit)))
    assert cross_entropy_loss(torch.zeros(2), torch.zeros(2)).item() == pytest.approx(2 * np.log(2))


def test_replay_buffer_appends_then_overwrites_random_slots():
    g = torch.Generator().manual_seed(0)
    buf = ReplayBuffer(4, 1)
    buf.add(np.array([[1.0], [2.0], [3.0]]), g)
    assert buf.size == 3 and buf.data[:3, 0].tolist() == [1.0, 2.0, 3.0]
    buf.add(np.array([[4.0], [5.0], [6.0]]), g)
    assert buf.size == 4
    values = set(buf.data[:, 0].tolist())
    assert values <= {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}
    assert values & {5.0, 6.0}  # 4 filled the last free slot, 5 and 6 overwrote slots
    assert set(buf.sample(50, g)[:, 0].tolist()) <= values
    other = ReplayBuffer(4, 1)
    other.load_state(buf.state())
    assert torch.equal(other.data, buf.data) and other.size == 4
    with pytest.raises(ValueError, match="does not fit"):
        ReplayBuffer(2, 1).load_state(buf.state())


def test_learned_return_sums_each_episode_of_a_batch(config_doc, tmp_path):
    batch = Batch.__new__(Batch)
    batch.episode_end = np.array([0, 1, 0, 0, 1, 0], bool)  # episodes (1,2) (3,4,5) (6,)
    assert batch.mean_episode_sum(np.arange(1.0, 7.0)) == pytest.approx((3 + 12 + 6) / 3)
    train(TrainConfig.model_validate(config_doc("smoke_gaifo.yaml")), RunDir(tmp_path))
    row = RunDir(tmp_path).read_metrics()[-1]
    assert row["learned_episode_return"] > 0  # softplus rewards are positive


def test_the_style_reward_comes_from_the_discriminator_updated_on_this_batch(config_doc, tmp_path):
    """DeepMimic's amp_agent.py updates D on the iteration's samples before PPO reads the
    style reward: the logged reward is the updated D's on the batch."""
    from mimic.learn.train import Trainer

    trainer = Trainer(TrainConfig.model_validate(config_doc("smoke_amp.yaml")), RunDir(tmp_path))
    try:
        batch = trainer.sampler.collect(trainer.actor, 1, rate=1.0)
        agent = torch.as_tensor(batch.extras["amp_obs"])
        amp = trainer.learner
        with torch.no_grad():
            before = style_reward(amp.disc(agent), amp.cfg.style_reward_scale).mean().item()
        stats = amp.update(batch, trainer.generator)
        with torch.no_grad():
            after = style_reward(amp.disc(agent), amp.cfg.style_reward_scale).mean().item()
        assert abs(after - before) > 1e-4  # the update moved D on these samples
        assert stats["style_reward_mean"] == pytest.approx(after, rel=1e-5)
    finally:
        trainer.close()
