"""Can the physics follow a clip open-loop? bench/pd_tracking.py's diagnostic, for one clip.

From reference-state starts at random times, every control step sets the PD targets to the
clip's joint rotations at the step's end (exponential maps of spherical joints, knee and
elbow angles), with no feedback; reports the mean time to the first fall, the fall rate and
the env's pose error and DTW cost. `mimic motion import` runs it on each imported clip.
"""

import os

import gymnasium as gym
import numpy as np

from mimic import quat
from mimic.env_ids import IMITATE_ID
from mimic.envs.action import ActionMap
from mimic.motion.clip import load_motion


def reference_actions(motion, actions: ActionMap, times: np.ndarray) -> np.ndarray:
    """Normalised actions (T, A) whose PD targets are the clip's joint rotations at `times`."""
    poses = motion.sample_pose(times)
    physical = []
    for j in motion.skeleton.joints:
        o = j.pose_offset
        if j.type == "spherical":
            physical.append(quat.to_axis_angle(poses[:, o : o + 4]))
        elif j.type == "revolute":
            physical.append(poses[:, o : o + 1])
    physical = np.concatenate(physical, axis=1)
    return np.clip((physical - actions.mean) / actions.half_range, -1.0, 1.0)


def open_loop_tracking(
    clip: str | os.PathLike, episodes: int = 2, horizon: float = 3.0, seed: int = 0
) -> dict[str, float]:
    motion = load_motion(clip)
    env = gym.make(IMITATE_ID, motion=str(clip), horizon=horizon)
    u = env.unwrapped
    actions = ActionMap(motion.skeleton)
    rng = np.random.default_rng(seed)
    times, falls, errors, costs = [], [], [], []
    for ep in range(episodes):
        t0 = float(rng.uniform(0.0, motion.duration))
        env.reset(seed=seed + ep, options={"time": t0})
        plan = reference_actions(
            motion, actions, t0 + np.arange(1, u.horizon_steps + 2) / u.control_hz
        )
        steps, info = 0, {}
        while True:
            _, _, terminated, truncated, info = env.step(plan[steps])
            steps += 1
            if terminated or truncated:
                break
        clip_end = terminated and not info.get("fallen", False) and info.get("valid", True)
        falls.append(float(terminated and not clip_end))
        times.append(steps / u.control_hz)
        errors.append(info["pose_error"])
        costs.append(info["dtw_cost"])
    env.close()
    return {
        "episodes": episodes,
        "horizon_s": horizon,
        "time_to_fall_s": round(float(np.mean(times)), 4),
        "fall_rate": round(float(np.mean(falls)), 4),
        "pose_error_m": round(float(np.mean(errors)), 4),
        "dtw_cost": round(float(np.mean(costs)), 4),
    }
