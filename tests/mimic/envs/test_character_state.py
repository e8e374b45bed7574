"""The simulated character's state read from MuJoCo (compiled kernel) equals the clip's numpy
forward kinematics, and the fast clip -> qpos/qvel map equals Character's."""

from dataclasses import fields

import mujoco
import numpy as np
import pytest

from mimic.envs.character_state import CharacterState, state_from_clip
from mimic.envs.model import build_env_model
from mimic.envs.simulated import SimulatedCharacter
from mimic.envs.state_map import StateMap
from mimic.motion import load_motion, motion_path


@pytest.fixture(scope="module")
def env_model():
    return build_env_model("humanoid3d", 1 / 240, (0, 1, 2))


@pytest.mark.parametrize(("clip", "t"), [("walk", 0.3), ("spinkick", 0.77), ("backflip", 1.1)])
def test_mujoco_state_equals_clip_kinematics(env_model, clip, t):
    ch = env_model.character
    motion = load_motion(motion_path(clip))
    pose, vel = motion.sample_pose(t), motion.sample_velocity(t)
    data = mujoco.MjData(ch.model)
    smap = StateMap(ch)
    data.qpos[:] = smap.qpos(pose)
    data.qvel[:] = smap.qvel(data.qpos, pose, vel)
    mujoco.mj_forward(ch.model, data)
    reader = SimulatedCharacter(ch, env_model.velocity_sensors)
    reader.read(data)
    sim = reader.state()
    ref = state_from_clip(ch.skeleton, pose, vel)
    for f in fields(CharacterState):
        np.testing.assert_allclose(
            getattr(sim, f.name), getattr(ref, f.name), atol=1e-9, err_msg=f.name
        )


def test_batched_clip_kinematics_match_single_states():
    motion = load_motion(motion_path("cartwheel"))
    times = np.array([0.0, 0.4, 1.9])
    batch = state_from_clip(
        motion.skeleton, motion.sample_pose(times), motion.sample_velocity(times)
    )
    for i, t in enumerate(times):
        one = state_from_clip(motion.skeleton, motion.sample_pose(t), motion.sample_velocity(t))
        for f in fields(CharacterState):
            np.testing.assert_allclose(
                getattr(batch.take(i), f.name), getattr(one, f.name), atol=1e-12
            )


def test_state_map_equals_character_mapping(env_model):
    ch = env_model.character
    smap = StateMap(ch)
    motion = load_motion(motion_path("dance_b"))
    for t in (0.2, 1.3, 2.4):
        pose, vel = motion.sample_pose(t), motion.sample_velocity(t)
        qpos = smap.qpos(pose)
        np.testing.assert_allclose(qpos, ch.pose_to_qpos(pose), atol=1e-12)
        np.testing.assert_allclose(
            smap.qvel(qpos, pose, vel), ch.velocity_to_qvel(pose, vel), atol=1e-12
        )


def test_translated_moves_positions_only():
    motion = load_motion(motion_path("walk"))
    s = state_from_clip(motion.skeleton, motion.sample_pose(0.5), motion.sample_velocity(0.5))
    moved = s.translated(np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(
        moved.joint_pos - s.joint_pos, np.broadcast_to([1.0, 2.0, 3.0], (15, 3))
    )
    np.testing.assert_allclose(moved.com_pos - s.com_pos, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(moved.body_vel, s.body_vel)
    np.testing.assert_array_equal(moved.local_rot, s.local_rot)
