"""Failure-weighted starts in the env (reset option `start_weights`): the starts follow the
weights, episodes report their start bin and failure, and the batched env still gives a
single env's numbers."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from mimic.envs import IMITATE_ID, HumanoidImitateEnv
from mimic.envs.reset_options import start_bin

N = 3


@pytest.fixture(scope="module")
def env():
    return HumanoidImitateEnv(motion="walk", horizon=0.5)


def test_starts_fall_in_the_weighted_bins(env):
    duration = env.motion.duration
    env.set_start_weights([0.0, 0.0, 1.0, 0.0])
    times = [env.reset(seed=s)[1]["time"] for s in range(30)]
    assert min(times) >= duration / 2 and max(times) < 3 * duration / 4
    env.set_start_weights([3.0, 0.0, 0.0, 1.0])  # unnormalised: 3/4 in the first bin
    bins = [start_bin(env.reset(seed=s)[1]["time"], duration, 4) for s in range(400)]
    assert set(bins) == {0, 3}
    assert 0.65 < bins.count(0) / len(bins) < 0.85
    env.set_start_weights(None)
    times = [env.reset(seed=s)[1]["time"] for s in range(40)]
    assert np.std(times) > duration / 5  # uniform again
    assert env.start_bins == 0


def test_an_explicit_start_time_wins_over_the_weights(env):
    env.set_start_weights([1.0, 0.0])
    _, info = env.reset(seed=0, options={"time": 0.9 * env.motion.duration})
    assert info["time"] == pytest.approx(0.9 * env.motion.duration)
    env.set_start_weights(None)


def run_episode(env, action_scale, seed):
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    while True:
        a = rng.uniform(-action_scale, action_scale, size=28)
        _, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            return terminated, truncated, info
        assert not {"start_bin", "end_bin", "failed"} & set(info)  # at the episode's end only


def test_the_episode_end_reports_its_bins_and_failure(env):
    env.set_start_weights([0.0, 1.0, 0.0, 0.0])
    # large random actions make the character fall within 5 s; none hold it for 0.5 s
    long = HumanoidImitateEnv(motion="walk", horizon=5.0, reset_options={"start_weights": [0, 1]})
    terminated, _, info = run_episode(long, 1.0, 3)
    assert terminated and info["fallen"] and info["failed"] is True
    assert info["start_bin"] == 1
    # the fall's bin: where in the cycle the reference was at the last step
    assert info["end_bin"] == start_bin(info["time"], long.motion.duration, 2)
    long.close()
    _, truncated, info = run_episode(env, 0.0, 4)
    assert truncated and info["failed"] is False and info["start_bin"] == 1
    assert info["end_bin"] == start_bin(info["time"], env.motion.duration, 4)
    env.set_start_weights(None)
    _, _, info = run_episode(env, 0.0, 4)
    assert "start_bin" not in info and "failed" not in info


@pytest.mark.parametrize(
    "weights, message",
    [
        ([], "must be a list of numbers >= 0"),
        ([1.0, -0.5], "must be a list of numbers >= 0"),
        ([1.0, float("nan")], "must be a list of numbers >= 0"),
        ([[1.0], [2.0]], "must be a list of numbers >= 0"),
        ("abc", "must be a list of numbers >= 0"),
        ([0.0, 0.0], "must not be all zero"),
    ],
)
def test_bad_weights_are_refused_and_change_nothing(env, weights, message):
    env.set_start_weights([1.0, 1.0])
    with pytest.raises(ValueError, match=f"'start_weights' {message}"):
        env.set_start_weights(weights)
    assert env.start_bins == 2
    with pytest.raises(ValueError, match="start_weights"):
        env.reset(seed=0, options={"start_weights": weights})
    env.set_start_weights(None)


def test_start_bin_of_times_past_a_cycle():
    assert start_bin(0.0, 2.0, 4) == 0
    assert start_bin(1.99, 2.0, 4) == 3
    assert start_bin(2.0, 2.0, 4) == 3  # the clip's end belongs to its last bin
    assert start_bin(2.6, 2.0, 4) == 1  # one cycle on: 0.6 s into the clip


def flat_diff(got, want, path=""):
    """Largest |got − want| over nested step outputs; keys, masks and dtypes must agree."""
    if isinstance(want, tuple):
        return max(
            flat_diff(g, w, f"{path}[{i}]") for i, (g, w) in enumerate(zip(got, want, strict=True))
        )
    if isinstance(want, dict):
        assert set(got) == set(want), (path, sorted(set(got) ^ set(want)))
        return max((flat_diff(got[k], want[k], f"{path}/{k}") for k in want), default=0.0)
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape and got.dtype == want.dtype, (path, got.dtype, want.dtype)
    if want.dtype == object:
        assert [g is None for g in got] == [w is None for w in want], path
        return max(
            (flat_diff(g, w) for g, w in zip(got, want, strict=True) if w is not None), default=0.0
        )
    if want.dtype == bool or want.dtype.kind == "i":
        assert np.array_equal(got, want), path
        return 0.0
    d = np.abs(got.astype(float) - want.astype(float))
    return float(d[np.isfinite(d)].max(initial=0.0))


def test_batched_env_matches_single_envs_with_weighting_on():
    kwargs = {"horizon": 0.7}
    vec = gym.make_vec(IMITATE_ID, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)
    ref = SyncVectorEnv(
        [lambda: gym.make(IMITATE_ID, **kwargs) for _ in range(N)],
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    weights = [0.1, 0.6, 0.05, 0.25]
    vec.unwrapped.set_start_weights(weights)
    ref.call("set_start_weights", weights)
    worst = flat_diff(vec.reset(seed=11), ref.reset(seed=11))
    rng = np.random.default_rng(1)
    ends, failures, bins = 0, 0, set()
    for _ in range(300):
        actions = rng.uniform(-0.4, 0.4, size=(N, 28)).astype(np.float32)
        got, want = vec.step(actions), ref.step(actions)
        worst = max(worst, flat_diff(got, want))
        final = want[4].get("final_info", {})
        if "_start_bin" in final:
            ended = final["_start_bin"]
            ends += int(ended.sum())
            failures += int(final["failed"][ended].sum())
            bins |= set(final["start_bin"][ended].tolist())
    vec.close()
    ref.close()
    assert worst <= 1e-9
    assert ends > 10 and 0 < failures < ends  # falls and horizon ends, both reported
    assert bins <= {0, 1, 2, 3} and 1 in bins
