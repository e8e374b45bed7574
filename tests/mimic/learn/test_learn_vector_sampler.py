"""The sampler on batched humanoid envs (mimic/learn/vector_slots.py): the samples of one
env per slot, however the slots are spread, and runs that resume exactly across both paths."""

import numpy as np
import pytest
import torch

from mimic.envs import AMP_ID, HEADING_AMP_ID, IMITATE_ID
from mimic.learn.config import PolicyConfig, RolloutConfig, TrainConfig
from mimic.learn.policy import PolicySpec, probe_env
from mimic.learn.rollout import Sampler, env_threads
from mimic.learn.train import TrainingStopped, reproducible, train
from mimic.learn.vector_slots import VectorSlotGroup
from mimic.runs.rundir import RunDir
from tests.mimic.learn.test_learn_sampler import RATE, SEED, per_slot_reference

KWARGS = {"horizon": 1.0}  # 30-step episodes: ends, falls and resets within an iteration
FIELDS = ("obs", "actions", "stochastic", "log_probs", "rewards", "next_obs", "terminated")


def _policy(env_id):
    obs_dim, act_dim, scaling, _ = probe_env(env_id, KWARGS, "none")
    cfg = PolicyConfig(hidden=[16], init_std=0.3, init_output_scale=1.0)
    torch.manual_seed(0)
    spec = PolicySpec.from_config(cfg, obs_dim, act_dim, scaling)
    return spec, spec.build(), scaling


@pytest.mark.parametrize("num_envs,workers,finish", [(3, 0, False), (4, 2, True)])
def test_batched_env_slots_give_the_per_slot_samples(num_envs, workers, finish):
    spec, policy, scaling = _policy(IMITATE_ID)
    steps, cap = 40, 25
    rollout = RolloutConfig(
        samples_per_iter=num_envs * steps,
        num_envs=num_envs,
        num_workers=workers,
        finish_episodes=finish,
        max_episode_steps_cap=cap,
        env_threads=2,
    )
    expected = per_slot_reference(
        policy, scaling, num_envs, steps, 2, finish, cap, IMITATE_ID, KWARGS
    )
    with Sampler(IMITATE_ID, KWARGS, "none", SEED, rollout, spec) as sampler:
        for k, (obs, actions, rewards, ends, next_obs) in enumerate(expected):
            batch = sampler.collect(policy, k, RATE)
            np.testing.assert_array_equal(batch.obs, obs)
            np.testing.assert_array_equal(batch.actions, actions)
            np.testing.assert_array_equal(batch.rewards, rewards)
            np.testing.assert_array_equal(batch.episode_end, ends)
            np.testing.assert_array_equal(batch.next_obs, next_obs)
            assert len(batch.episode_returns) > 0
        lengths = sampler.shared.arrays["length"]
    if finish:  # slots stopped at different steps: the early ones waited
        assert len(set(lengths.tolist())) > 1


def test_stopped_slots_are_not_stepped():
    """finish_episodes: a slot that has stopped sits out the batched env's steps (a masked
    step), not stepped on and put back: the physics runs exactly the samples collected."""
    spec, policy, _ = _policy(IMITATE_ID)
    rollout = RolloutConfig(
        samples_per_iter=4 * 40, num_envs=4, finish_episodes=True, max_episode_steps_cap=25
    )
    with Sampler(IMITATE_ID, KWARGS, "none", SEED, rollout, spec) as sampler:
        env = sampler.groups[0].group.env
        stepped, calls = [], []
        step = env.step

        def counted(actions, active=None):
            stepped.append(env.num_envs if active is None else int(np.sum(active)))
            return step(actions, active=active)

        def refused(*args):
            calls.append(args)

        env.step, env.get_state, env.set_state = counted, refused, refused
        for k in range(2):
            sampler.collect(policy, k, RATE)
            lengths = sampler.shared.arrays["length"].tolist()
            assert len(set(lengths)) > 1 and sum(stepped) == sum(lengths)
            stepped.clear()
    assert not calls


@pytest.mark.parametrize("env_id", [IMITATE_ID, AMP_ID, HEADING_AMP_ID])
def test_batched_and_per_env_paths_give_the_same_batches(env_id):
    """Every field of the batch, the info features, reward terms and episode figures too."""
    spec, policy, _ = _policy(env_id)
    keys = ["amp_obs"] if env_id != IMITATE_ID else []
    batches = {}
    for batched, workers in ((False, 0), (True, 0), (True, 2)):
        rollout = RolloutConfig(
            samples_per_iter=160,
            num_envs=4,
            num_workers=workers,
            finish_episodes=True,
            max_episode_steps_cap=25,
            batched_env=batched,
        )
        with Sampler(env_id, KWARGS, "none", SEED, rollout, spec, keys) as sampler:
            batches[batched, workers] = [sampler.collect(policy, k, RATE) for k in range(2)]
    want = batches.pop((False, 0))
    for got in batches.values():
        for g, w in zip(got, want, strict=True):
            for name in (*FIELDS, "episode_end"):
                np.testing.assert_array_equal(getattr(g, name), getattr(w, name), err_msg=name)
            for k in keys:
                np.testing.assert_array_equal(g.extras[k], w.extras[k])
            assert g.reward_terms == w.reward_terms and g.reward_terms
            assert g.episode_returns == w.episode_returns
            assert g.episode_lengths == w.episode_lengths
            assert g.episode_metrics == w.episode_metrics
            assert g.invalid_episodes == w.invalid_episodes


def test_humanoid_ids_get_batched_groups_and_gymnasium_tasks_do_not():
    spec, _, _ = _policy(IMITATE_ID)
    rollout = RolloutConfig(samples_per_iter=8, num_envs=2)
    with Sampler(IMITATE_ID, KWARGS, "none", SEED, rollout, spec) as sampler:
        assert isinstance(sampler.groups[0].group, VectorSlotGroup)
    off = rollout.model_copy(update={"batched_env": False})
    with Sampler(IMITATE_ID, KWARGS, "none", SEED, off, spec) as sampler:
        assert not isinstance(sampler.groups[0].group, VectorSlotGroup)


def test_env_threads_are_the_cpus_shared_out_and_never_more():
    cpus = env_threads(RolloutConfig(env_threads=256), 1)
    assert cpus >= 1
    assert env_threads(RolloutConfig(), 1) == cpus
    assert env_threads(RolloutConfig(num_envs=8, num_workers=2), 2) == max(cpus // 2, 1)
    assert env_threads(RolloutConfig(env_threads=1), 4) == 1


def _rows(path) -> list[dict]:
    return [reproducible(r) for r in RunDir(path).read_metrics()]


def test_a_run_resumes_exactly_across_the_batched_and_per_env_paths(tmp_path, config_doc):
    doc = config_doc("smoke_deepmimic.yaml")
    doc.update(iterations=3, checkpoint_every=5, eval_episodes=0)
    doc["rollout"].update(num_envs=3)

    def cfg(batched: bool, workers: int) -> TrainConfig:
        d = {**doc, "rollout": {**doc["rollout"], "batched_env": batched, "num_workers": workers}}
        return TrainConfig.model_validate(d)

    train(cfg(True, 0), RunDir(tmp_path / "whole"))
    for name, first, then in (
        ("to_batched", (False, 0), (True, 2)),
        ("to_per_env", (True, 0), (False, 0)),
    ):
        with pytest.raises(TrainingStopped):  # after iteration 0, not a scheduled checkpoint
            train(cfg(*first), RunDir(tmp_path / name), should_stop=lambda: True)
        train(cfg(*then), RunDir(tmp_path / name))
        assert _rows(tmp_path / "whole") == _rows(tmp_path / name), name
