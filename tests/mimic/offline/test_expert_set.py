"""The observation-only expert set: kinematic playbacks of the clip from random times."""

import numpy as np

from mimic.learn.env_factory import make_env
from mimic.offline.expert_set import expert_transitions

ENV = {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk"}}


def test_playbacks_are_chains_of_the_horizon_from_different_times():
    x = expert_transitions(ENV, trajectories=4, horizon=0.5, seed=3)
    assert np.bincount(x["trajectory"]).tolist() == [15, 15, 15, 15]  # 0.5 s at 30 Hz
    for i in range(4):
        obs, nxt = x["obs"][x["trajectory"] == i], x["next_obs"][x["trajectory"] == i]
        np.testing.assert_array_equal(obs[1:], nxt[:-1])  # s' of one step is s of the next
    starts = x["obs"][np.searchsorted(x["trajectory"], range(4)), 0]  # the clip phase
    assert len(set(np.round(starts, 6))) == 4


def test_states_follow_the_clip():
    """Each pair is the env's own kinematic playback: the same numbers step for step."""
    x = expert_transitions(ENV, trajectories=1, horizon=0.3, seed=5)
    env = make_env(ENV["id"], {**ENV["kwargs"], "kinematic": True, "horizon": 0.3})
    obs, _ = env.reset(seed=5)
    np.testing.assert_array_equal(x["obs"][0], obs)
    duration = env.unwrapped.motion.duration
    for k in range(len(x["obs"])):
        nxt, *_ = env.step(np.zeros(env.action_space.shape))
        np.testing.assert_array_equal(x["next_obs"][k], nxt)
    env.close()
    dphase = np.diff(x["obs"][:, 0]) % 1.0
    np.testing.assert_allclose(dphase, (1 / 30) / duration, atol=1e-5)
