"""Every reset option does what it says."""

import mujoco
import numpy as np
import pytest

from mimic import quat
from mimic.envs import HumanoidImitateEnv
from mimic.envs.character_state import heading, state_from_clip


@pytest.fixture(scope="module")
def env():
    return HumanoidImitateEnv(motion="walk")


def sim_pose_vel(env):
    d = env.data
    return env.character.qpos_to_pose(d.qpos), env.character.qvel_to_velocity(d.qpos, d.qvel)


def test_time_starts_the_reference_there(env):
    _, info = env.reset(seed=0, options={"time": 0.5})
    assert info["time"] == 0.5 and info["phase"] == pytest.approx(0.5 / env.motion.duration)
    pose, vel = sim_pose_vel(env)
    np.testing.assert_allclose(pose[7:], env.motion.sample_pose(0.5)[7:], atol=1e-9)
    np.testing.assert_allclose(vel, env.motion.sample_velocity(0.5), atol=1e-9)


def test_time_beyond_a_cyclic_clip_moves_the_root_on(env):
    t = 0.5 + env.motion.duration
    env.reset(seed=0, options={"time": t})
    pose, _ = sim_pose_vel(env)
    assert pose[0] == pytest.approx(env.motion.sample_pose(t)[0])  # one cycle further in x
    assert env.phase == pytest.approx(0.5 / env.motion.duration)


def test_frame_index(env):
    _, info = env.reset(seed=0, options={"frame_index": 7})
    assert info["time"] == pytest.approx(env.motion.frame_times[7])
    with pytest.raises(ValueError, match="frame_index' must be in 0..38"):
        env.reset(options={"frame_index": 39})


def test_random_start_times_cover_the_clip(env):
    times = [env.reset(seed=s)[1]["time"] for s in range(40)]
    assert min(times) >= 0.0 and max(times) <= env.motion.duration
    assert np.std(times) > env.motion.duration / 5


def local_angles(env, pose, ref_pose):
    """Rotation angle between the simulated and the reference local rotation, per joint."""
    out = {}
    for j in env.character.skeleton.joints[1:]:
        o = j.pose_offset
        if j.type == "spherical":
            out[j.name] = quat.angle(
                quat.multiply(quat.conjugate(ref_pose[o : o + 4]), pose[o : o + 4])
            )
        elif j.type == "revolute":
            out[j.name] = abs(pose[o] - ref_pose[o])
    return out


@pytest.mark.parametrize("knee_rotation", [False, True])
def test_random_rotation_spares_hips_and_ankles(env, knee_rotation):
    moved = {}
    for seed in range(8):
        env.reset(
            seed=seed,
            options={"time": 0.5, "random_rotation": True, "knee_rotation": knee_rotation},
        )
        pose, _ = sim_pose_vel(env)
        for name, angle in local_angles(env, pose, env.motion.sample_pose(0.5)).items():
            moved[name] = max(moved.get(name, 0.0), angle)
    theta = np.deg2rad(40.0)
    for name, angle in moved.items():
        if "hip" in name or "ankle" in name or ("knee" in name and not knee_rotation):
            assert angle < 1e-6, name
        else:
            assert 0.05 < angle <= theta + 1e-6, name


def test_rotation_range(env):
    env.reset(seed=3, options={"time": 0.5, "random_rotation": True, "rotation_range_deg": 5.0})
    pose, _ = sim_pose_vel(env)
    angles = local_angles(env, pose, env.motion.sample_pose(0.5))
    assert max(angles.values()) <= np.deg2rad(5.0) + 1e-9


def test_state_noise_is_bounded_by_epsilon(env):
    eps = 0.01
    env.reset(seed=4, options={"time": 0.5, "state_noise": eps})
    assert not env._offset.any()  # no lift at this time: the pose is as drawn
    pose, vel = sim_pose_vel(env)
    ref_pose, ref_vel = env.motion.sample_pose(0.5), env.motion.sample_velocity(0.5)
    # quaternions are renormalised after the noise, which moves them by about ε as well
    assert 0 < np.max(np.abs(pose - ref_pose)) <= 2 * eps
    dv = np.abs(vel - ref_vel)
    assert 0 < np.max(dv) <= eps + 1e-9


@pytest.mark.parametrize("alpha", [0.0, 0.5])
def test_velocity_scale(env, alpha):
    env.reset(seed=0, options={"time": 0.5, "velocity_scale": alpha})
    _, vel = sim_pose_vel(env)
    np.testing.assert_allclose(vel, alpha * env.motion.sample_velocity(0.5), atol=1e-9)


def test_random_heading_turns_reference_and_character_together():
    env = HumanoidImitateEnv(motion="walk", kinematic=True)
    env.reset(seed=0, options={"time": 0.5})
    h0 = heading(env.simulated_state().root_rot)
    env.reset(seed=1, options={"time": 0.5, "random_heading": True})
    h1 = heading(env.simulated_state().root_rot)
    assert abs(np.angle(np.exp(1j * (h1 - h0)))) > 0.05
    assert heading(env.reference_state().root_rot) == pytest.approx(h1)
    _, reward, *_ = env.step(np.zeros(28, dtype=np.float32))
    assert reward == pytest.approx(1.0, abs=1e-9)


def test_ground_penetration_lifts_the_character_not_the_reference():
    env = HumanoidImitateEnv(motion="punch")
    clip_state = state_from_clip(
        env.motion.skeleton, env.motion.sample_pose(0.0), env.motion.sample_velocity(0.0)
    )
    env.reset(seed=0, options={"time": 0.0})  # this frame's foot is 2.9 cm in the ground
    mujoco.mj_kinematics(env.model, env.data)
    assert env._clearance.lowest(env.data) == pytest.approx(0.001, abs=1e-9)
    lift = env.simulated_state().root_pos[1] - clip_state.root_pos[1]
    assert 0.02 < lift < 0.04
    np.testing.assert_allclose(env.reference_state().root_pos, clip_state.root_pos, atol=1e-12)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"tiem": 0.3}, "unknown reset option"),
        ({"time": 0.3, "frame_index": 2}, "exclude each other"),
        ({"state_noise": -1}, "'state_noise' must be a number >= 0"),
        ({"random_heading": "yes"}, "'random_heading' must be True or False"),
        ({"time": float("nan")}, "finite"),
    ],
)
def test_bad_reset_options_are_named(env, options, message):
    with pytest.raises(ValueError, match=message):
        env.reset(options=options)
