"""The observation-only expert set from the reference motion alone (docs/offline/README.md §2).

Each trajectory is a kinematic playback of the clip (the env's `kinematic=True`: the
character is set to the reference pose and velocity every step, actions are ignored) from a
random start time, with the ground penetration resolved only at the start (the env's reset
lift), for the horizon. The result is (s, s') pairs in the observation space of the behaviour
env, which is what the (s, s') discriminator of eq. 6.1 compares the policy's transitions to.
"""

from typing import Any

import numpy as np

from mimic.learn.env_factory import make_env


def expert_transitions(
    env_spec: dict[str, Any], trajectories: int, horizon: float | None, seed: int
) -> dict[str, np.ndarray]:
    """{"obs", "next_obs"} (n, S) float32 and "trajectory" (n,) from kinematic playbacks."""
    if trajectories < 1:
        raise ValueError(f"trajectories must be at least 1, got {trajectories}")
    kwargs = {**env_spec.get("kwargs", {}), "kinematic": True, "episode_metrics": False}
    if horizon is not None:
        kwargs["horizon"] = horizon
    env = make_env(env_spec["id"], kwargs)
    zero = np.zeros(env.action_space.shape)
    obs_l, next_l, traj = [], [], []
    try:
        for i in range(trajectories):
            obs, _ = env.reset(seed=seed + i)  # a random start time (RSI) per trajectory
            done = False
            while not done:
                nxt, _, terminated, truncated, _ = env.step(zero)
                obs_l.append(obs)
                next_l.append(nxt)
                traj.append(i)
                obs, done = nxt, terminated or truncated
    finally:
        env.close()
    return {
        "obs": np.asarray(obs_l, dtype=np.float32),
        "next_obs": np.asarray(next_l, dtype=np.float32),
        "trajectory": np.asarray(traj, dtype=np.int64),
    }
