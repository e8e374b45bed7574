"""Each termination rule fires on a constructed case and not on the reference replayed
kinematically."""

import mujoco
import numpy as np
import pytest

from mimic.characters import load_skeleton
from mimic.envs import HumanoidAMPEnv, HumanoidImitateEnv
from mimic.envs.model import build_env_model
from mimic.envs.termination import default_fall_bodies
from mimic.eval import buffer_size, episode_metrics, pose_sample
from mimic.motion import shipped_motions

ZERO = np.zeros(28, dtype=np.float32)


@pytest.mark.parametrize("clip", sorted(shipped_motions()))
def test_kinematic_replay_of_every_clip_never_falls(clip):
    env = HumanoidImitateEnv(motion=clip, kinematic=True)
    env.reset(seed=0, options={"time": 0.0})
    steps = int(np.ceil(env.motion.duration * env.control_hz)) + 3
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(ZERO)
        assert not info["fallen"] and info["valid"]
        assert reward == pytest.approx(1.0, abs=1e-9)
        if terminated:  # only an acyclic clip's end
            assert not env.motion.is_cyclic
            # the first step whose reference time reaches the end
            assert info["time"] >= env.motion.duration - 1e-9
            assert info["time"] - env.control_dt < env.motion.duration - 1e-9
            break
    else:
        assert env.motion.is_cyclic


def test_default_fall_bodies_per_clip():
    sk = load_skeleton()
    assert "right_ankle" not in default_fall_bodies(sk, "walk")
    assert len(default_fall_bodies(sk, "walk")) == 13
    assert set(default_fall_bodies(sk, "crawl")) == {"root", "chest", "neck"}
    assert "right_wrist" not in default_fall_bodies(sk, "cartwheel")
    assert default_fall_bodies(sk, "roll") == () == default_fall_bodies(sk, "getup_faceup")
    assert HumanoidImitateEnv(motion="roll").fall_bodies == ()


@pytest.mark.parametrize(("height", "counted"), [(-0.0005, True), (0.0005, False)])
def test_a_contact_counts_once_the_body_touches(height, counted):
    built = build_env_model("humanoid3d", 1 / 240, (0,))  # the root (pelvis sphere) only
    m = built.character.model
    d = mujoco.MjData(m)
    # upright: the pelvis sphere (r 0.09) sits 0.07 above the root joint -> bottom at z − 0.02
    d.qpos[3:7] = [np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0]
    d.qpos[2] = 0.02 + height
    mujoco.mj_forward(m, d)
    assert bool(d.sensordata[built.fall_sensors][0]) == counted


def test_fall_contact_terminates():
    env = HumanoidImitateEnv(motion="getup_facedown", fall_bodies=["right_elbow"])
    env.reset(seed=0, options={"time": 0.0})  # resting on the right elbow
    _, _, terminated, truncated, info = env.step(ZERO)
    assert terminated and not truncated and info["fallen"] and info["valid"]
    # the same start with the clip's own rule (get-ups: no contact termination) goes on
    env = HumanoidImitateEnv(motion="getup_facedown")
    env.reset(seed=0, options={"time": 0.0})
    _, _, terminated, _, info = env.step(ZERO)
    assert not terminated and not info["fallen"]


def test_acyclic_clip_end_terminates_imitation_but_not_amp():
    imitate = HumanoidImitateEnv(motion="kick", kinematic=True)
    imitate.reset(seed=0, options={"time": imitate.motion.duration - 2 / 30})
    results = [imitate.step(ZERO)[2] for _ in range(2)]
    assert results == [False, True]
    amp = HumanoidAMPEnv(motion="kick", kinematic=True)
    amp.reset(seed=0, options={"time": amp.motion.duration - 2 / 30})
    for _ in range(5):
        _, _, terminated, truncated, _ = amp.step(ZERO)
        assert not terminated and not truncated


def test_horizon_truncates_and_reports_episode_metrics():
    env = HumanoidImitateEnv(motion="walk", kinematic=True, horizon=0.5)
    env.reset(seed=0)
    for k in range(15):
        _, _, terminated, truncated, info = env.step(ZERO)
        assert not terminated
        assert truncated == (k == 14)
    # a perfect replay: DTW cost 0, plus 1 for the sample short of ceil(30·0.5) + 2 = 17
    assert info["dtw_cost"] == pytest.approx(1.0, abs=1e-9)
    assert info["pose_error"] == pytest.approx(0.0, abs=1e-9)


def test_runaway_velocity_marks_the_episode_invalid():
    env = HumanoidImitateEnv(motion="walk", fall_bodies=[])
    env.reset(seed=0, options={"time": 0.5, "velocity_scale": 200.0})
    _, _, terminated, truncated, info = env.step(ZERO)
    assert terminated and not truncated
    assert info["valid"] is False


def test_episode_metrics_equal_the_batch_dtw_of_the_episode():
    env = HumanoidImitateEnv(motion="walk", horizon=2.0)
    env.reset(seed=4)
    sim, ref = [], []

    def record():
        sim.append(pose_sample(env.simulated_state().joint_pos))
        ref.append(pose_sample(env.reference_state().joint_pos))

    record()
    rng = np.random.default_rng(1)
    while True:
        _, _, terminated, truncated, info = env.step(rng.uniform(-0.3, 0.3, 28).astype(np.float32))
        record()
        if terminated or truncated:
            break
    assert len(sim) > 5  # it fell after a few steps, or ran the 2 s
    want = episode_metrics(np.array(sim), np.array(ref), buffer_size(2.0))
    assert info["dtw_cost"] == pytest.approx(want["dtw_cost"], rel=1e-9)
    assert info["pose_error"] == pytest.approx(want["pose_error"], rel=1e-9)


def test_contact_is_the_stiffest_mujoco_takes_unless_given():
    import gymnasium as gym

    import mimic.envs  # noqa: F401

    env = gym.make("mimic/HumanoidImitate-v0")
    m = env.unwrapped.model
    np.testing.assert_allclose(m.geom_solref, [[2 / 240, 1.0]] * m.ngeom)
    np.testing.assert_allclose(m.geom_solimp[:, :3], [[0.99, 0.99, 0.001]] * m.ngeom)
    soft = gym.make("mimic/HumanoidImitate-v0", contact_solref=(0.02, 1.0), timestep=1 / 120)
    np.testing.assert_allclose(soft.unwrapped.model.geom_solref, [[0.02, 1.0]] * m.ngeom)
    with pytest.raises(ValueError, match="below 2 × the physics step"):
        gym.make("mimic/HumanoidImitate-v0", contact_solref=(0.005, 1.0))
