"""DTW cost and pose error (spec §12)."""

import numpy as np
import pytest

from mimic.eval import (
    buffer_size,
    cost_matrix,
    dtw_cost,
    episode_metrics,
    frame_costs,
    pose_sample,
)


def seq(values):
    """1-entry, 1-D samples (N, 1, 1) so costs are plain |a − b|."""
    return np.asarray(values, dtype=float)[:, None, None]


def brute_force_dtw(c: np.ndarray) -> float:
    n, m = c.shape
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d[i, j] = c[i - 1, j - 1] + min(d[i - 1, j - 1], d[i - 1, j], d[i, j - 1])
    return d[n, m]


def test_identical_sequences_cost_nothing():
    a = np.random.default_rng(0).normal(size=(20, 15, 3))
    assert dtw_cost(a, a) == 0.0


def test_hand_computed_alignment():
    # a = 0 1 2, b = 0 0 1 2: the extra 0 aligns with 0 at no cost
    assert dtw_cost(seq([0, 1, 2]), seq([0, 0, 1, 2])) == 0.0
    # a = 0 2, b = 0 1 2: the 1 pairs with 0 or 2 at cost 1
    assert dtw_cost(seq([0, 2]), seq([0, 1, 2])) == 1.0


def test_cost_matrix_matches_direct_distances():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(7, 15, 3)), rng.normal(size=(5, 15, 3))
    direct = np.linalg.norm(a[:, None] - b[None], axis=-1).mean(axis=-1)
    np.testing.assert_allclose(cost_matrix(a, b), direct, atol=1e-9)


def test_matches_the_textbook_recursion():
    rng = np.random.default_rng(1)
    for n, m in [(1, 1), (1, 7), (9, 4), (30, 31)]:
        a, b = rng.normal(size=(n, 15, 3)), rng.normal(size=(m, 15, 3))
        assert dtw_cost(a, b) == pytest.approx(brute_force_dtw(cost_matrix(a, b)), rel=1e-12)


def test_warping_costs_less_than_a_time_shift():
    t = np.linspace(0, 2 * np.pi, 60)
    a, b = seq(np.sin(t)), seq(np.sin(t - 0.3))
    assert dtw_cost(a, b) < frame_costs(a, b).sum()


def test_frame_cost_is_the_mean_joint_distance():
    a = np.zeros((1, 2, 3))
    b = np.array([[[3.0, 4.0, 0.0], [0.0, 0.0, 1.0]]])
    assert frame_costs(a, b)[0] == pytest.approx((5.0 + 1.0) / 2)


def test_pose_sample_is_root_relative_with_the_root_height():
    joints = np.array([[1.0, 0.9, 2.0], [1.0, 1.1, 2.0], [1.5, 0.5, 2.0]])
    s = pose_sample(joints)
    np.testing.assert_allclose(s, [[0.0, 0.9, 0.0], [0.0, 0.2, 0.0], [0.5, -0.4, 0.0]])


def test_buffer_size_and_missing_steps():
    assert buffer_size(20.0) == 602  # DeepMimic's 20 s test buffer
    assert buffer_size(10.0) == 302
    a = np.zeros((10, 15, 3))
    m = episode_metrics(a, a, size=602)
    assert m["dtw_cost"] == 592.0 and m["pose_error"] == 0.0


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="equal"):
        episode_metrics(np.zeros((3, 15, 3)), np.zeros((4, 15, 3)), 10)
    with pytest.raises(ValueError, match="non-empty"):
        dtw_cost(np.zeros((0, 15, 3)), np.zeros((3, 15, 3)))
