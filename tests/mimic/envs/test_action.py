"""Action -> PD targets: the exp-map path equals quaternion + Euler decomposition."""

import numpy as np

from mimic import quat
from mimic.characters import euler, load_skeleton
from mimic.envs.action import ActionMap, expmap_to_xyz


def test_expmap_to_hinges_matches_quaternion_path():
    rng = np.random.default_rng(0)
    v = np.concatenate([rng.normal(size=(200, 3)) * 1.5, [[0.0, 0.0, 0.0], [1e-9, 0.0, 0.0]]])
    want = euler.quat_to_xyz(quat.from_axis_angle(v))
    np.testing.assert_allclose(expmap_to_xyz(v), want, atol=1e-9)


def test_expmap_norm_is_clipped_to_two_pi():
    v = np.array([[9.0, 0.0, 0.0]])  # |v| > 2π -> a full turn: identity
    np.testing.assert_allclose(expmap_to_xyz(v), [[0.0, 0.0, 0.0]], atol=1e-9)


def test_zero_action_targets_identity_and_mid_range():
    amap = ActionMap(load_skeleton())
    targets = amap.hinge_targets(np.zeros(28))
    revolute = [9, 16, 20, 27]
    np.testing.assert_allclose(targets[revolute], [-1.57, 1.57, -1.57, 1.57])
    np.testing.assert_allclose(np.delete(targets, revolute), 0.0, atol=1e-12)


def test_out_of_box_actions_are_clipped():
    amap = ActionMap(load_skeleton())
    np.testing.assert_allclose(
        amap.hinge_targets(np.full(28, 5.0)), amap.hinge_targets(np.ones(28))
    )
