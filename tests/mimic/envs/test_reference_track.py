"""The reference track read by a physics-driven env: every row and state it hands out is the
clip at that step, at chunk boundaries, after resets, restores and cycle wraps alike."""

import gymnasium as gym
import numpy as np
import pytest

from mimic.envs import IMITATE_ID, step_kernel
from mimic.envs.character_state import state_from_clip
from mimic.envs.reference import ReferenceTrack
from mimic.envs.reset_options import heading_rotation
from mimic.envs.reward import end_effector_features
from mimic.motion import shipped_motions

MOTIONS = list(shipped_motions())


def fresh(track: ReferenceTrack, k: int):
    """Step k of a track computed on its own: (state, reference row)."""
    t = np.array([track.time(k)])
    pose, vel = track.motion.sample_pose(t), track.motion.sample_velocity(t)
    if track.heading_angle:
        pose, vel = heading_rotation(pose, vel, track.heading_angle)
    states = state_from_clip(track.motion.skeleton, pose, vel)
    rows = step_kernel.reference_rows(
        states, end_effector_features(states, np.array(track.motion.skeleton.end_effectors))
    )
    return states.take(0), rows[0]


def test_every_read_of_a_running_episode_is_its_step(monkeypatch):
    """20,000 physics steps over every shipped clip and random start phases, with resets:
    each row(k) and state(k) the envs ask for equals the clip at step k."""
    reads = {"rows": 0, "states": 0}
    row, state = ReferenceTrack.row, ReferenceTrack.state

    def checked_row(self, k):
        got = row(self, k)
        np.testing.assert_allclose(got, fresh(self, k)[1], rtol=0, atol=1e-12, err_msg=f"row {k}")
        reads["rows"] += 1
        return got

    def checked_state(self, k):
        got = state(self, k)
        np.testing.assert_allclose(
            got.joint_pos, fresh(self, k)[0].joint_pos, rtol=0, atol=1e-12, err_msg=f"state {k}"
        )
        reads["states"] += 1
        return got

    monkeypatch.setattr(ReferenceTrack, "row", checked_row)
    monkeypatch.setattr(ReferenceTrack, "state", checked_state)
    rng = np.random.default_rng(7)
    per_clip = 20_000 // len(MOTIONS) + 1
    longest = 0
    for motion in MOTIONS:
        # no fall bodies: episodes run past several chunk boundaries (31, 95, 159, ...)
        env = gym.make(
            IMITATE_ID, motion=motion, horizon=10.0, fall_bodies=[],
            reset_options={"random_heading": True},
        )  # fmt: skip
        env.reset(seed=int(rng.integers(1 << 30)))
        k = 0
        for _ in range(per_clip):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, 28))
            k += 1
            longest = max(longest, k)
            if terminated or truncated or rng.random() < 1 / 250:  # resets at random phases
                env.reset()
                k = 0
        env.close()
    assert longest > 200  # episodes crossed chunk boundaries
    assert reads["rows"] > 40_000 and reads["states"] > 0


def test_a_snapshot_past_the_first_chunks_continues_identically():
    """Restored at k = 100 and 150 (chunks rebuilt from −1), the next rewards are the
    continuing env's."""
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.2, 0.2, size=(200, 28))
    env = gym.make(IMITATE_ID, motion="walk", fall_bodies=[])
    env.reset(seed=4)
    for k in range(1, 151):
        env.step(actions[k - 1])
        if k in (100, 150):
            snap = env.unwrapped.get_state()
            want = [env.step(a)[1] for a in actions[k : k + 30]]
            other = gym.make(IMITATE_ID, motion="walk", fall_bodies=[])
            other.reset(seed=0)
            other.unwrapped.set_state(snap)
            got = [other.step(a)[1] for a in actions[k : k + 30]]
            assert got == want, f"restored at step {k}"
            env.unwrapped.set_state(snap)  # and carry on from the snapshot


@pytest.mark.parametrize("motion", ["walk", "run"])
def test_the_reference_root_follows_the_character_across_100_cycle_wraps(motion):
    """At every wrap of a cyclic clip the reference root's ground-plane position is re-synced
    to the character's (DeepMimic's SyncKinCharNewCycle), and between wraps it moves only by
    the clip's own displacement. Episode i starts where a wrap falls on the chunk boundary
    31 + 64·i, the first read of a new chunk."""
    env = gym.make(IMITATE_ID, motion=motion, horizon=60.0, fall_bodies=[], episode_metrics=False)
    u = env.unwrapped
    dt, length = u.control_dt, u.motion.duration
    clip = u.motion.sample_pose(np.arange(0, 200) * dt)[:, :3]
    max_step = np.abs(np.diff(clip, axis=0)).max(axis=0) + 1e-9
    rng = np.random.default_rng(3)
    wraps, on_boundary = 0, 0
    for i in range(5):
        boundary = 31 + 64 * i
        t0 = np.ceil(boundary * dt / length) * length - boundary * dt + 0.5 * dt
        env.reset(seed=i, options={"time": float(t0)})
        cycle, prev_ref = u._ref.cycle(0), u.reference_state().root_pos
        for _ in range(20 * round(length / dt) + boundary):
            env.step(rng.uniform(-0.2, 0.2, 28))
            ref, sim = u.reference_state().root_pos, u.simulated_state().root_pos
            if u._ref.cycle(u._k) != cycle:
                cycle = u._ref.cycle(u._k)
                wraps += 1
                on_boundary += (u._k - 31) % 64 == 0
                np.testing.assert_allclose(ref[[0, 2]], sim[[0, 2]], atol=1e-12, err_msg=u._k)
            else:
                assert np.all(np.abs(ref - prev_ref) <= max_step), u._k
            prev_ref = ref
    assert wraps >= 100 and on_boundary >= 5


def test_a_lifted_start_leaves_the_reference_at_the_clips_heights():
    """RSI starts of the run clip that penetrate the ground lift the character, not the
    reference: its root and end effectors stay at the clip's heights."""
    env = gym.make(IMITATE_ID, motion="run")
    u = env.unwrapped
    lifted = 0
    for seed in range(40):
        env.reset(seed=seed)
        t = np.array([u._ref.time(0)])
        clip_root = u.motion.sample_pose(t)[0, :3]
        sim, ref = u.simulated_state().root_pos, u.reference_state().root_pos
        np.testing.assert_allclose(ref, clip_root, atol=1e-12)
        if sim[1] > clip_root[1] + 1e-6:
            lifted += 1
            np.testing.assert_allclose(sim[[0, 2]], clip_root[[0, 2]], atol=1e-9)
    assert lifted >= 5  # the run clip's RSI starts penetrate often (about half of them)
