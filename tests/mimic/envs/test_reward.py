"""Reward terms: 1 when the simulated state is the reference state, falling off with the error
DeepMimic's scales give, 0 once fallen; the AMP env's task-only reward and expert data; the
heading reward."""

import math

import mujoco
import numpy as np
import pytest

from mimic.envs import (
    HumanoidAMPEnv,
    HumanoidHeadingAMPEnv,
    HumanoidImitateEnv,
    expert_amp_observations,
)
from mimic.envs.character_state import state_from_clip
from mimic.envs.reward import (
    IMITATION_WEIGHTS,
    heading_task_reward,
    imitation_errors,
    imitation_reward,
)


def sim_and_ref(env: HumanoidImitateEnv, t: float, qpos_change=None):
    """The env's character set to the clip state at t (optionally changed), and the clip's."""
    pose, vel = env.motion.sample_pose(t), env.motion.sample_velocity(t)
    d = env.data
    d.qpos[:] = env._smap.qpos(pose)
    d.qvel[:] = env._smap.qvel(d.qpos, pose, vel)
    if qpos_change is not None:
        qpos_change(d)
    mujoco.mj_forward(env.model, d)
    env._sim.read(d)
    return env._sim.state(), state_from_clip(env.motion.skeleton, pose, vel)


@pytest.mark.parametrize(("clip", "t"), [("walk", 0.4), ("backflip", 0.9), ("crawl", 2.0)])
def test_reward_is_one_when_the_simulated_state_is_the_reference(clip, t):
    env = HumanoidImitateEnv(motion=clip)
    sim, ref = sim_and_ref(env, t)
    sk = env.character.skeleton
    errors = imitation_errors(sim, ref, sk.joint_weights(), np.array(sk.end_effectors))
    assert max(errors.values()) < 1e-12
    total, terms = imitation_reward(errors, IMITATION_WEIGHTS)
    assert total == pytest.approx(1.0, abs=1e-12)
    assert set(terms) == {"pose", "velocity", "end_effector", "root", "com"}


def test_a_bent_elbow_costs_what_the_pose_scale_says():
    env = HumanoidImitateEnv(motion="walk")
    sk = env.character.skeleton
    elbow = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_JOINT, "right_elbow")

    def bend(d):
        d.qpos[env.model.jnt_qposadr[elbow]] += 0.3

    sim, ref = sim_and_ref(env, 0.4, bend)
    errors = imitation_errors(sim, ref, sk.joint_weights(), np.array(sk.end_effectors))
    w_elbow = sk.joint_weights()[sk.joint("right_elbow").id]
    assert errors["pose"] == pytest.approx(w_elbow * 0.3**2, rel=1e-9)
    assert errors["velocity"] == pytest.approx(0.0, abs=1e-12)  # velocities untouched
    assert errors["end_effector"] > 0.0  # the right hand moved
    assert errors["root"] == pytest.approx(0.0, abs=1e-12)
    _, terms = imitation_reward(errors, IMITATION_WEIGHTS)
    assert terms["pose"] == pytest.approx(math.exp(-2.0 * w_elbow * 0.09), rel=1e-9)


def test_root_offset_enters_the_root_term():
    env = HumanoidImitateEnv(motion="walk")
    sk = env.character.skeleton

    def lift(d):
        d.qpos[2] += 0.1  # MuJoCo z = clip y

    sim, ref = sim_and_ref(env, 0.4, lift)
    errors = imitation_errors(sim, ref, sk.joint_weights(), np.array(sk.end_effectors))
    assert errors["root"] == pytest.approx(0.01, rel=1e-9)
    # end effectors are measured from the ground: 4 × (0.1 m)²
    assert errors["end_effector"] == pytest.approx(4 * 0.01, rel=1e-9)
    assert errors["pose"] == pytest.approx(0.0, abs=1e-12)


def test_reward_weights_are_normalised_and_configurable():
    errors = {"pose": 0.1, "velocity": 1.0, "end_effector": 0.0, "root": 0.0, "com": 0.0}
    only_pose = {"pose": 2.0, "velocity": 0.0, "end_effector": 0.0, "root": 0.0, "com": 0.0}
    total, _ = imitation_reward(errors, only_pose)
    assert total == pytest.approx(math.exp(-0.2))


def test_fallen_character_gets_zero_reward():
    # The face-down start rests on the right elbow (lifted to 1 mm above the ground).
    env = HumanoidImitateEnv(motion="getup_facedown", fall_bodies=["right_elbow"])
    env.reset(seed=0, options={"time": 0.0})
    _, reward, terminated, _, info = env.step(np.zeros(28, dtype=np.float32))
    assert info["fallen"] and terminated and reward == 0.0
    assert info["reward_pose"] > 0.0  # the terms are still reported


def test_amp_env_reward_is_the_task_reward_and_expert_data_comes_from_its_clip():
    env = HumanoidAMPEnv(motion="walk")
    assert not hasattr(env, "discriminator")  # the discriminator is the learner's
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(28, dtype=np.float32))
    assert reward == 0.0 and info["reward_task"] == 0.0 and "reward_style" not in info
    assert info["amp_obs"].shape == (226,)
    expert = HumanoidAMPEnv.expert_transitions("walk", control_hz=30.0)
    x = expert.sample(5, np.random.default_rng(0))
    assert x.shape == (5, expert.size) == (5, 226) and x.dtype == np.float32
    assert expert.control_dt == pytest.approx(1 / 30) and not expert.local_root
    # the clip's transitions, as mimic.envs draws them (their match with the env's amp_obs
    # along a kinematic replay: test_amp_features.py)
    want = expert_amp_observations(env.motion, 5, np.random.default_rng(0), 1 / 30, False)
    np.testing.assert_array_equal(x, want.astype(np.float32))
    heading = HumanoidHeadingAMPEnv.expert_transitions("run", control_hz=30.0)
    assert heading.local_root and heading.motion.name == "run"


def test_heading_task_reward():
    dt = 1 / 30
    before = np.zeros(3)
    # 2 m/s straight along heading 0 (+x) with target 2 m/s: full reward
    assert heading_task_reward(before, np.array([2 * dt, 0, 0]), dt, 0.0, 2.0) == pytest.approx(1.0)
    # 1 m/s short of the target speed: exp(-0.25)
    assert heading_task_reward(before, np.array([dt, 0, 0]), dt, 0.0, 2.0) == pytest.approx(
        math.exp(-0.25)
    )
    # faster than the target is not punished
    assert heading_task_reward(before, np.array([3 * dt, 0, 0]), dt, 0.0, 2.0) == 1.0
    # moving the other way gets nothing; heading π/2 points along −z
    assert heading_task_reward(before, np.array([-dt, 0, 0]), dt, 0.0, 2.0) == 0.0
    assert heading_task_reward(before, np.array([0, 0, -2 * dt]), dt, np.pi / 2, 2.0) == (
        pytest.approx(1.0)
    )
