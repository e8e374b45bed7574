"""The batched envs (mimic/envs/vector.py) give the numbers of N independent single envs."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

from mimic.envs import AMP_ID, HEADING_AMP_ID, IMITATE_ID
from mimic.envs.vector_tasks import AMPVectorEnv, HeadingAMPVectorEnv, ImitateVectorEnv

IDS = {IMITATE_ID: ImitateVectorEnv, AMP_ID: AMPVectorEnv, HEADING_AMP_ID: HeadingAMPVectorEnv}
N = 3
TOL = 1e-9


def make_vec(env_id, **kwargs):
    return gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)


def singles(env_id, **kwargs):
    """N single envs, reset and autoreset as the batched env does (SAME_STEP)."""
    envs = [lambda: gym.make(env_id, **kwargs) for _ in range(N)]
    return SyncVectorEnv(envs, autoreset_mode=AutoresetMode.SAME_STEP)


def max_diff(got, want, path="") -> float:
    """Largest |got − want| over (nested) step outputs; keys, masks, dtypes must agree."""
    if isinstance(want, tuple):
        pairs = enumerate(zip(got, want, strict=True))
        return max(max_diff(g, w, f"{path}[{i}]") for i, (g, w) in pairs)
    if isinstance(want, dict):
        assert set(got) == set(want), (path, sorted(set(got) ^ set(want)))
        return max((max_diff(got[k], want[k], f"{path}/{k}") for k in want), default=0.0)
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape and got.dtype == want.dtype, (path, got.dtype, want.dtype)
    if want.dtype == object:  # final_obs: arrays where an episode ended, else None
        assert [g is None for g in got] == [w is None for w in want], path
        pairs = zip(got, want, strict=True)
        return max((max_diff(g, w, path) for g, w in pairs if w is not None), default=0.0)
    if want.dtype == bool:
        assert np.array_equal(got, want), path
        return 0.0
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want), err_msg=path)
    d = np.abs(got.astype(float) - want.astype(float))
    return float(d[np.isfinite(d)].max(initial=0.0))


@pytest.mark.parametrize("env_id", list(IDS))
def test_same_numbers_as_single_envs(env_id):
    """600 steps of random actions: falls, horizon truncations, resets and cycle wraps."""
    kwargs = {"horizon": 0.7}
    vec, ref = make_vec(env_id, nthread=2, **kwargs), singles(env_id, **kwargs)
    worst = max_diff(vec.reset(seed=7), ref.reset(seed=7))
    rng = np.random.default_rng(0)
    falls = truncations = wraps = metrics = 0
    phase = None
    for _ in range(600):
        actions = rng.uniform(-0.3, 0.3, size=(N, 28)).astype(np.float32)
        got, want = vec.step(actions), ref.step(actions)
        worst = max(worst, max_diff(got, want))
        _, _, terminated, truncated, info = want
        ended = terminated | truncated
        if ended.any():
            final = info["final_info"]
            falls += int((final["fallen"] & ended).sum())
            metrics += int(final.get("_dtw_cost", np.zeros(N, bool)).sum())
        truncations += int(truncated.sum())
        if phase is not None:
            wraps += int(((info["phase"] < phase) & ~ended).sum())
        phase = info["phase"]
    vec.close()
    ref.close()
    assert worst <= TOL
    assert falls > 5 and truncations > 2 and wraps > 5  # the heading env mostly falls
    if env_id != HEADING_AMP_ID:  # the heading env has no episode metrics by default
        assert metrics == falls + truncations


@pytest.mark.parametrize("env_id", list(IDS))
def test_make_vec_spaces_and_metadata(env_id):
    vec = make_vec(env_id, nthread=2)
    assert type(vec) is IDS[env_id]
    assert vec.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    single = gym.make(env_id)
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space == batch_space(single.observation_space, N)
    assert vec.action_space == batch_space(single.action_space, N)
    obs, info = vec.reset(seed=1)
    assert obs.dtype == np.float32 and obs in vec.observation_space
    assert info["amp_obs"].shape == (N, 226) and info["_amp_obs"].all()
    vec.action_space.seed(0)
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
    assert obs in vec.observation_space
    assert reward.shape == terminated.shape == truncated.shape == (N,)
    assert reward.dtype == np.float64 and terminated.dtype == truncated.dtype == np.bool_
    with pytest.raises(ValueError):
        vec.step(np.zeros((N + 1, 28)))
    with pytest.raises(ValueError):
        vec.step(np.full((N, 28), np.nan))
    for active in (np.zeros(N, bool), np.ones(N), np.ones(N + 1, bool)):
        with pytest.raises(ValueError):
            vec.step(np.zeros((N, 28)), active=active)
    vec.close()


def test_seed_mapping_and_reset_mask():
    """Slot i of reset(seed=s) is a single env's reset(seed=s + i); a list seeds each slot."""
    vec = make_vec(IMITATE_ID)
    single = gym.make(IMITATE_ID)
    obs, _ = vec.reset(seed=10)
    for i in range(N):
        np.testing.assert_array_equal(obs[i], single.reset(seed=10 + i)[0])
    obs, _ = vec.reset(seed=[4, None, 6])
    np.testing.assert_array_equal(obs[0], single.reset(seed=4)[0])
    np.testing.assert_array_equal(obs[2], single.reset(seed=6)[0])
    mask = np.array([False, True, False])
    again, info = vec.reset(seed=[None, 8, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(again[[0, 2]], obs[[0, 2]])
    np.testing.assert_array_equal(again[1], single.reset(seed=8)[0])
    assert info["_time"].tolist() == mask.tolist()


def run(env, actions, batched):
    """Slot 0's (or the single env's) steps to the end of its episode."""
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(np.tile(a, (N, 1)) if batched else a)
        if batched:
            ended = terminated[0] or truncated[0]
            obs, reward = info["final_obs"][0] if ended else obs[0], reward[0]
        else:
            ended = terminated or truncated
        out.append((obs, reward, bool(ended)))
        if ended:
            break
    return out


def same(got, want):
    assert len(got) == len(want) > 0
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g[0], w[0])
        assert g[1:] == w[1:]


@pytest.mark.parametrize("env_id", [IMITATE_ID, HEADING_AMP_ID])
def test_slot_state_moves_between_batched_and_single_envs(env_id):
    """get_state(i) is HumanoidEnv.get_state()'s snapshot: either env continues it exactly."""
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.2, 0.2, size=(40, 28)).astype(np.float32)
    vec, single = make_vec(env_id, horizon=2.0), gym.make(env_id, horizon=2.0).unwrapped
    vec.reset(seed=3)
    run(vec, actions[:10], True)
    state = vec.get_state(0)
    want = run(vec, actions[10:], True)
    single.reset(seed=99)
    single.set_state(state)
    same(run(single, actions[10:], False), want)
    other = make_vec(env_id, horizon=2.0)
    other.reset(seed=5)
    other.set_state(0, state)
    same(run(other, actions[10:], True), want)


@pytest.mark.parametrize("active", [None, [False, True, True]])
def test_diverging_step_matches_single_env(active):
    """A huge velocity: MuJoCo warns and resets the state within the substeps; the batch
    steps that slot as mj_step does (also in a masked step)."""
    vec, single = make_vec(IMITATE_ID), gym.make(IMITATE_ID).unwrapped
    vec.reset(seed=2)
    state = vec.get_state(1)
    m = single.model
    qvel = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS)
    state["physics"][qvel + 6 : qvel + m.nv] = 1e160
    vec.set_state(1, state)
    single.reset(seed=0)
    single.set_state(state)
    a = np.zeros(28, dtype=np.float32)
    before = vec.get_state(0)
    obs, reward, terminated, truncated, info = vec.step(np.tile(a, (N, 1)), active=active)
    if active is not None:  # slot 0 sat the step out
        np.testing.assert_array_equal(vec.get_state(0)["physics"], before["physics"])
    s_obs, s_reward, s_terminated, s_truncated, s_info = single.step(a)
    assert single.data.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number > 0
    np.testing.assert_array_equal(obs[1] if not terminated[1] else info["final_obs"][1], s_obs)
    assert (reward[1], terminated[1], truncated[1]) == (s_reward, s_terminated, s_truncated)


def single_step(env, action):
    """One step of a single env as a SAME_STEP slot: (obs, reward, terminated, truncated, step
    info, reset info or None)."""
    obs, reward, terminated, truncated, info = env.step(action)
    if not (terminated or truncated):
        return obs, reward, terminated, truncated, info, None
    final_obs = obs
    obs, reset_info = env.reset()
    return obs, reward, terminated, truncated, {**info, "final_obs": final_obs}, reset_info


@pytest.mark.parametrize("env_id", list(IDS))
def test_masked_step_advances_only_the_active_slots(env_id):
    """step(actions, active=mask) over 600 steps of random masks: each slot gives the numbers
    of a single env stepped only when the slot is active, through falls, truncations, resets
    and cycle wraps; an inactive slot's results are its last observation, reward 0, no end and
    info masks False."""
    n, kwargs = 4, {"horizon": 0.7}
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    envs = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, _ = vec.reset(seed=7)
    for i, env in enumerate(envs):
        np.testing.assert_array_equal(obs[i], env.reset(seed=7 + i)[0])
    rng = np.random.default_rng(0)
    worst, ends, falls, truncations, wraps, metrics, skipped = 0.0, 0, 0, 0, 0, 0, 0
    phase = np.full(n, np.nan)
    for _ in range(600):
        mask = rng.uniform(size=n) < 0.6
        mask[rng.integers(n)] |= not mask.any()
        actions = rng.uniform(-0.3, 0.3, size=(n, 28)).astype(np.float32)
        last = obs
        obs, reward, terminated, truncated, info = vec.step(actions, active=mask)
        final = info.get("final_info", {})
        for i in np.flatnonzero(~mask):
            np.testing.assert_array_equal(obs[i], last[i])
            assert (reward[i], terminated[i], truncated[i]) == (0.0, False, False)
            assert not any(info[k][i] for k in info if k.startswith("_"))
            skipped += 1
        for i in np.flatnonzero(mask):
            s_obs, s_reward, s_term, s_trunc, s_info, reset_info = single_step(envs[i], actions[i])
            assert (terminated[i], truncated[i]) == (s_term, s_trunc)
            worst = max(worst, abs(reward[i] - s_reward), max_diff(obs[i], s_obs))
            ended = reset_info is not None
            if ended:  # the ended episode's last observation and info, then the new one's
                assert info["_final_obs"][i] and info["_final_info"][i]
                worst = max(worst, max_diff(info["final_obs"][i], s_info.pop("final_obs")))
            step_info = final if ended else info
            for key, value in s_info.items():
                assert step_info[f"_{key}"][i], key
                worst = max(worst, max_diff(step_info[key][i], value, key))
            if ended:
                for key, value in reset_info.items():
                    assert info[f"_{key}"][i]
                    worst = max(worst, max_diff(info[key][i], value, key))
                ends += 1
                falls += int(s_info["fallen"])
                truncations += int(s_trunc)
                metrics += int("dtw_cost" in s_info)
            elif info["phase"][i] < phase[i]:
                wraps += 1
            phase[i] = np.nan if ended else info["phase"][i]
    vec.close()
    for env in envs:
        env.close()
    assert worst <= TOL
    assert falls > 5 and truncations > 2 and wraps > 5 and skipped > 500
    if env_id != HEADING_AMP_ID:  # the heading env has no episode metrics by default
        assert metrics == ends
