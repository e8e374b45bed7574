"""The batched sampler: the samples of a plain per-slot loop, however the slots are spread."""

import numpy as np
import pytest
import torch

from mimic.envs import IMITATE_ID
from mimic.learn.acting import batched_means
from mimic.learn.config import PolicyConfig, RolloutConfig, TrainConfig
from mimic.learn.env_factory import make_env
from mimic.learn.policy import PolicySpec, probe_env
from mimic.learn.rollout import Sampler
from mimic.learn.train import TrainingStopped, reproducible, train
from mimic.runs.rundir import RunDir

ENV = "Hopper-v5"  # its MuJoCo state is saved: episodes carry over iterations
SEED = 3
RATE = 0.6


def _policy():
    obs_dim, act_dim, scaling, _ = probe_env(ENV, {}, "box")
    cfg = PolicyConfig(hidden=[16], init_std=0.4, init_output_scale=1.0)
    torch.manual_seed(0)
    spec = PolicySpec.from_config(cfg, obs_dim, act_dim, scaling)
    return spec, spec.build(), scaling


def per_slot_reference(
    policy, scaling, num_envs, steps, iterations, finish, cap, env_id=ENV, kwargs=None
):
    """Each slot alone: its own env and generator, one policy forward per slot and step."""
    envs = [make_env(env_id, kwargs) for _ in range(num_envs)]
    rngs = [np.random.default_rng([SEED, i]) for i in range(num_envs)]
    obs = []
    for i, env in enumerate(envs):
        seed = int(np.random.SeedSequence([SEED, i]).generate_state(1)[0])
        obs.append(env.reset(seed=seed)[0].astype(np.float32))
    std = policy.log_std.exp().detach().numpy().astype(np.float64)
    batches = []
    for _ in range(iterations):
        rows = {i: [] for i in range(num_envs)}  # per slot: (obs, action, reward, end, next)
        active, t = list(range(num_envs)), 0
        while active:
            still = []
            for i in active:
                with torch.no_grad():
                    mean = batched_means(policy, obs[i][None])[0]
                noise = rngs[i].standard_normal(len(std))
                a = mean + std * noise if rngs[i].random() < RATE else mean
                next_obs, r, term, trunc, _ = envs[i].step(scaling.to_env(a))
                next_obs = next_obs.astype(np.float32)
                ended = term or trunc
                t_i = t + 1
                stop = t_i >= steps and (not finish or ended or t_i >= steps + cap)
                rows[i].append((obs[i], a.astype(np.float32), r, ended or stop, next_obs))
                obs[i] = envs[i].reset()[0].astype(np.float32) if ended else next_obs
                if not stop:
                    still.append(i)
            active, t = still, t + 1
        flat = [step for i in range(num_envs) for step in rows[i]]
        batches.append([np.asarray([s[k] for s in flat]) for k in range(5)])
    return batches


@pytest.mark.parametrize("workers,finish", [(0, False), (2, False), (3, True)])
def test_batched_sampler_gives_the_per_slot_samples(workers, finish):
    spec, policy, scaling = _policy()
    steps, cap = 40, 25
    rollout = RolloutConfig(
        samples_per_iter=4 * steps,
        num_envs=4,
        num_workers=workers,
        finish_episodes=finish,
        max_episode_steps_cap=cap,
    )
    expected = per_slot_reference(policy, scaling, 4, steps, 2, finish, cap)
    with Sampler(ENV, {}, "box", SEED, rollout, spec) as sampler:
        for k, (obs, actions, rewards, ends, next_obs) in enumerate(expected):
            batch = sampler.collect(policy, k, RATE)
            np.testing.assert_array_equal(batch.obs, obs)
            np.testing.assert_array_equal(batch.actions, actions)
            np.testing.assert_array_equal(batch.rewards, rewards)
            np.testing.assert_array_equal(batch.episode_end, ends)
            np.testing.assert_array_equal(batch.next_obs, next_obs)
            assert 0 < batch.stochastic.mean() < 1
    if finish:  # slots went past their share to end their episodes
        assert len(expected[0][0]) > 4 * steps


def _tiny(workers: int) -> dict:
    return {
        "env": {"id": ENV},
        "algo": {"name": "ppo", "gamma": 0.99, "epochs": 2, "minibatch_size": 64},
        "policy": {"hidden": [16], "value_hidden": [16], "init_std": 0.5},
        "rollout": {"samples_per_iter": 240, "num_envs": 4, "num_workers": workers},
        "iterations": 4,
        "checkpoint_every": 10,
        "eval_episodes": 0,
    }


def test_a_run_resumed_on_other_worker_processes_continues_exactly(tmp_path):
    def rows(name):
        return [reproducible(r) for r in RunDir(tmp_path / name).read_metrics()]

    train(TrainConfig.model_validate(_tiny(2)), RunDir(tmp_path / "whole"))
    calls = []
    with pytest.raises(TrainingStopped):
        stop = lambda: calls.append(1) or len(calls) == 2  # noqa: E731
        train(TrainConfig.model_validate(_tiny(0)), RunDir(tmp_path / "split"), stop)
    train(TrainConfig.model_validate(_tiny(2)), RunDir(tmp_path / "split"))
    assert rows("whole") == rows("split")
    assert [r["step"] for r in rows("split")] == [0, 1, 2, 3]


def test_episodes_the_env_flags_invalid_are_left_out_of_the_batch():
    """The humanoid at a 1/30 s physics step under full-range random actions diverges in about
    half its 3 s episodes (info["valid"] False); their steps are dropped, as DeepMimic drops an
    invalid path, and the valid episodes stay."""
    kwargs = {"timestep": 1 / 30, "horizon": 3.0, "fall_bodies": []}
    obs_dim, act_dim, scaling, _ = probe_env(IMITATE_ID, kwargs, "box")
    policy_cfg = PolicyConfig(hidden=[16], init_std=0.6)
    policy = PolicySpec.from_config(policy_cfg, obs_dim, act_dim, scaling).build()
    rollout = RolloutConfig(samples_per_iter=1200, num_envs=2, finish_episodes=True)
    spec = PolicySpec.from_config(policy_cfg, obs_dim, act_dim, scaling)
    with Sampler(IMITATE_ID, kwargs, "box", SEED, rollout, spec) as sampler:
        batch = sampler.collect(policy, 0, 1.0)
        a = sampler.shared.arrays
        stepped, dropped = int(a["length"].sum()), int(a["dropped"].sum())
    assert batch.invalid_episodes > 0 and len(batch.episode_returns) > 0
    assert dropped > 0 and len(batch) == stepped - dropped
    # what is left is the valid episodes, whole: each slot stepped to an episode's end, and
    # with no fall bodies a valid episode runs its 90 steps
    assert all(n == 90 for n in batch.episode_lengths)
    assert len(batch) == 90 * len(batch.episode_returns) == 90 * int(batch.episode_end.sum())
