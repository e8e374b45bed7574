"""`mimic/SimEnv-v0` and its termination from a predicted state."""

import gymnasium as gym
import numpy as np
import pytest
import torch

from mimic.envs import termination
from mimic.envs.observation import POSE_SIZE
from mimic.learn.env_factory import make_env
from mimic.offline.dynamics import Ensemble
from mimic.offline.model_termination import PredictedTermination, agreement

ENV = {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk", "horizon": 1.0},
       "action_scaling": "none"}  # fmt: skip
OBS, ACT = 227, 28
ROOT_HEIGHT = 1  # after the phase
FIRST_VELOCITY = 1 + POSE_SIZE


def constant_drift_ensemble(path, drift: dict[int, float] | None = None, size: int = 2):
    """Members that predict s' = s + drift (zero output layers, Δ mean = drift)."""
    ens = Ensemble(OBS, ACT, [4], size)
    with torch.no_grad():
        for m in ens.members:
            m.out.weight.zero_()
            m.out.bias.zero_()
        for i, v in (drift or {}).items():
            ens.mean_d[i] = v
    ens.save(path, {"env": ENV})
    return str(path)


def test_a_still_model_runs_to_the_horizon_and_rotates_members(tmp_path):
    env = gym.make("mimic/SimEnv-v0", ensemble=constant_drift_ensemble(tmp_path / "e.pt"))
    members = []
    for ep in range(3):
        obs, info = env.reset(seed=ep)
        members.append(info["member"])
        steps, done = 0, False
        while not done:
            nxt, r, terminated, truncated, info = env.step(env.action_space.sample())
            steps += 1
            done = terminated or truncated
            assert r == 0.0 and info["bonus"] == 0.0  # identical members agree
            np.testing.assert_array_equal(nxt[1:], obs[1:])  # nothing moves
            obs = nxt
        assert truncated and not terminated and steps == 30
    assert members == [0, 1, 0]
    env.close()


def test_phase_follows_the_clock(tmp_path):
    env = make_env("mimic/SimEnv-v0", {"ensemble": constant_drift_ensemble(tmp_path / "e.pt")})
    obs, _ = env.reset(seed=1)
    real = make_env(ENV["id"], ENV["kwargs"])
    real_obs, _ = real.reset(seed=1)
    np.testing.assert_array_equal(obs, real_obs)  # the real env's reset distribution
    for _ in range(5):
        obs, *_ = env.step(np.zeros(ACT))
        real_obs, *_ = real.step(np.zeros(ACT))
        assert obs[0] == pytest.approx(real_obs[0], abs=1e-6)
    env.close()
    real.close()


def test_a_runaway_velocity_terminates_as_invalid(tmp_path):
    path = constant_drift_ensemble(tmp_path / "e.pt", {FIRST_VELOCITY + 3: 150.0})
    env = make_env("mimic/SimEnv-v0", {"ensemble": path})
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.zeros(ACT))
    assert terminated and not truncated and not info["valid"]
    env.close()


def test_a_sinking_character_falls(tmp_path):
    path = constant_drift_ensemble(tmp_path / "e.pt", {ROOT_HEIGHT: -0.3})
    env = make_env("mimic/SimEnv-v0", {"ensemble": path, "horizon": 2.0})
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(ACT))
        steps += 1
        if terminated or truncated:
            break
    assert terminated and info["fallen"] and info["valid"] and steps <= 4
    env.close()


def test_a_given_cost_becomes_the_negative_reward(tmp_path):
    path = constant_drift_ensemble(tmp_path / "e.pt")
    env = make_env("mimic/SimEnv-v0", {"ensemble": path, "cost": lambda s, a, s2: 2.5})
    env.reset(seed=0)
    assert env.step(np.zeros(ACT))[1] == -2.5
    env.close()


def test_a_model_of_another_env_is_refused(tmp_path):
    ens = Ensemble(10, 2, [4], 2)
    ens.save(tmp_path / "e.pt", {"env": ENV})
    with pytest.raises(Exception, match="predict 10 numbers"):
        make_env("mimic/SimEnv-v0", {"ensemble": str(tmp_path / "e.pt")})


def test_detector_matches_the_simulators_geometry_and_fall_flag():
    env = make_env(ENV["id"], {"motion": "walk"})
    detector = PredictedTermination(env)
    base = env.unwrapped
    m = base.model
    fall_body_ids = np.asarray(base.character.body_ids)[list(base.fall_bodies)]
    geoms = [g for g in range(m.ngeom) if g != base._ground and m.geom_bodyid[g] in fall_body_ids]
    clearance = termination.GroundClearance(m, np.array(geoms))
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    predicted, fallen = [], []
    for _ in range(600):
        obs, _, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, ACT))
        assert detector.lowest(obs) == pytest.approx(clearance.lowest(base.data), abs=1e-5)
        predicted.append(bool(detector.fallen(obs)))
        fallen.append(info["fallen"])
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    score = agreement(np.array(predicted), np.array(fallen))
    # a fall is a touch during the step; the detector sees its end (GROUND_TOLERANCE)
    assert score["falls"] > 10 and score["recall"] > 0.75 and score["precision"] > 0.5


def test_agreement_counts():
    s = agreement(np.array([1, 1, 0, 0, 1], bool), np.array([1, 0, 0, 1, 1], bool))
    assert s == {"precision": 2 / 3, "recall": 2 / 3, "steps": 5.0, "falls": 3.0, "detected": 3.0}
