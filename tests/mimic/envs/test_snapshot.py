"""get_state/set_state continue an episode bit for bit (mimic.learn.snapshot's interface)."""

import gymnasium as gym
import numpy as np
import pytest

from mimic.envs import HEADING_AMP_ID, IMITATE_ID
from mimic.learn.snapshot import get_env_state, set_env_state


def steps(env, actions):
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, reward, terminated, truncated, info["amp_obs"], info.get("dtw_cost")))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("env_id", [IMITATE_ID, HEADING_AMP_ID])
def test_restored_episode_continues_identically(env_id):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, size=(60, 28)).astype(np.float32)
    env = gym.make(env_id, motion="walk", horizon=1.5)
    env.reset(seed=3)
    steps(env, actions[:20])
    snapshot = get_env_state(env)
    want = steps(env, actions[20:])

    other = gym.make(env_id, motion="walk", horizon=1.5)
    other.reset(seed=99)  # another episode entirely, then overwritten
    set_env_state(other, snapshot)
    got = steps(other, actions[20:])
    assert len(got) == len(want) > 0
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g[0], w[0])
        assert g[1:4] == w[1:4]
        np.testing.assert_array_equal(g[4], w[4])
        assert g[5] == w[5]  # the episode's DTW cost at its end, too


def _whole_table(samples: np.ndarray, k: int) -> np.ndarray:
    """D[:k+2, :k+2] of the episode's DTW as states held it before the frontier, computed
    cell by cell with the env's own frame cost (the same arithmetic)."""
    from mimic.envs.step_kernel import _frame_cost

    n = k + 2
    d = np.full((n, n), np.inf)
    d[0, 0] = 0.0
    for i in range(1, n):
        for j in range(1, n):
            c = _frame_cost(samples[0, i - 1], samples[1, j - 1])
            d[i, j] = c + min(d[i - 1, j - 1], d[i - 1, j], d[i, j - 1])
    return d


def test_a_state_saved_with_the_whole_dtw_table_continues_identically():
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.2, 0.2, size=(60, 28)).astype(np.float32)
    env = gym.make(IMITATE_ID, motion="walk", horizon=1.5)
    env.reset(seed=5)
    steps(env, actions[:25])
    snapshot = get_env_state(env)
    want = steps(env, actions[25:])

    old = dict(snapshot["env"])
    frontier = old.pop("dtw_frontier")
    old["dtw"] = _whole_table(old["dtw_samples"], old["k"])
    np.testing.assert_array_equal(old["dtw"][-1], frontier[0])  # the frontier is its edges
    np.testing.assert_array_equal(old["dtw"][:, -1], frontier[1])
    other = gym.make(IMITATE_ID, motion="walk", horizon=1.5)
    other.reset(seed=0)
    set_env_state(other, {**snapshot, "env": old})
    got = steps(other, actions[25:])
    assert [g[5] for g in got] == [w[5] for w in want] and want[-1][5] is not None
