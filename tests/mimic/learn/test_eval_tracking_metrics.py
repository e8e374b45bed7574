"""The field's tracking metrics in an evaluation record: global MPJPE (mm) and success (the
PHC / ProtoMotions protocol), from the env's own simulated and reference states."""

import numpy as np
import pytest
import torch

from mimic.envs import IMITATE_ID
from mimic.learn.evaluate import evaluate_policy
from mimic.learn.networks import GaussianPolicy


def _policy(scale: float) -> GaussianPolicy:
    torch.manual_seed(0)
    return GaussianPolicy(227, 28, [16], init_output_scale=scale)


def test_a_kinematic_replay_tracks_perfectly():
    record = evaluate_policy(
        _policy(0.01), IMITATE_ID, {"motion": "walk", "horizon": 2.0, "kinematic": True}, 2, 0
    )
    assert record["mpjpe_mm"]["max"] < 1e-6
    assert record["success"]["mean"] == 1.0


def test_a_policy_that_falls_fails_and_its_mpjpe_is_the_mean_joint_distance():
    kwargs = {"motion": "walk", "horizon": 4.0}
    record = evaluate_policy(_policy(1.0), IMITATE_ID, kwargs, 2, 0)
    assert record["success"]["mean"] == 0.0
    assert all(e["terminated"] == 1.0 for e in record["episodes"])  # fell before 4 s
    # the same episode replayed by hand
    import gymnasium as gym

    env = gym.make(IMITATE_ID, **kwargs)
    policy = _policy(1.0)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    errors = [
        np.linalg.norm(
            u.simulated_state().joint_pos - u.reference_state().joint_pos, axis=-1
        ).mean()
    ]
    done = False
    while not done:
        with torch.no_grad():
            a = policy.mean_action(torch.as_tensor(obs)[None])[0].numpy().astype(np.float64)
        obs, _, terminated, truncated, _ = env.step(np.clip(a, -1, 1))
        done = terminated or truncated
        errors.append(
            np.linalg.norm(
                u.simulated_state().joint_pos - u.reference_state().joint_pos, axis=-1
            ).mean()
        )
    assert record["episodes"][0]["mpjpe_mm"] == pytest.approx(1000 * np.mean(errors), rel=1e-9)


def test_a_trajectory_that_drifts_past_half_a_metre_fails():
    from mimic.eval.tracking import frame_error, tracking_metrics

    ref = np.zeros((40, 15, 3))
    sim = ref.copy()
    sim[:, :, 0] = np.linspace(0.0, 0.6, 40)[:, None]  # every joint drifts along x
    errors = frame_error(sim, ref)
    assert np.flatnonzero(errors > 0.5)[0] == 33  # the first frame past 0.5 m
    assert tracking_metrics(errors, fell=False)["success"] == 0.0
    assert tracking_metrics(errors[:33], fell=False)["success"] == 1.0
    assert tracking_metrics(errors[:33], fell=True)["success"] == 0.0


def test_mpjpe_of_a_known_offset():
    from mimic.eval.tracking import frame_error, tracking_metrics

    ref = np.random.default_rng(0).normal(size=(10, 15, 3))
    sim = ref + np.array([0.03, 0.0, 0.04])  # 5 cm at every joint and frame
    assert tracking_metrics(frame_error(sim, ref), False)["mpjpe_mm"] == pytest.approx(50.0)
