"""The compiled per-step kernels give the numbers of the numpy functions on CharacterStates."""

import numpy as np
import pytest

from mimic.envs import HumanoidHeadingAMPEnv, HumanoidImitateEnv
from mimic.envs.observation import policy_observation
from mimic.envs.reward import IMITATION_WEIGHTS, imitation_errors, imitation_reward


def random_rollout(env, steps: int, seed: int):
    """Yield after every step of a rollout with small random actions."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        out = env.step(rng.uniform(-0.3, 0.3, 28).astype(np.float32))
        yield out
        if out[2] or out[3]:
            env.reset()


@pytest.mark.parametrize(
    ("cls", "world_root"), [(HumanoidImitateEnv, True), (HumanoidHeadingAMPEnv, False)]
)
def test_observation_kernel_matches_numpy(cls, world_root):
    env = cls(motion="walk")
    for obs, *_ in random_rollout(env, 30, seed=1):
        state = env.simulated_state()
        phase = env.phase if env.phase_input else None
        want = policy_observation(state, phase, world_root)
        np.testing.assert_allclose(obs[: len(want)], want, rtol=1e-5, atol=1e-5)


def test_imitation_error_kernel_matches_numpy():
    env = HumanoidImitateEnv(motion="spinkick")
    sk = env.character.skeleton
    for _, reward, _, _, info in random_rollout(env, 30, seed=2):
        want = imitation_errors(
            env.simulated_state(),
            env.reference_state(),
            sk.joint_weights(),
            np.array(sk.end_effectors),
        )
        got = env._imitation_errors()
        for k in want:
            assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-12), k
        total, terms = imitation_reward(want, IMITATION_WEIGHTS)
        assert info["reward_pose"] == pytest.approx(terms["pose"], rel=1e-9)
        assert reward == pytest.approx(0.0 if info["fallen"] else total, rel=1e-9)
