"""Can the physics follow a reference at all? Open-loop reference tracking per clip.

From a reference-state initialisation (RSI), every control step sets the PD targets to the
reference pose of the step's end (the action that names the clip's own joint rotations:
exponential maps of the spherical joints, angles of knees and elbows), with no feedback.
A controller that imitates must do better than this; if this falls within a fraction of a
second, the torque limits, gains or contacts leave a policy little room. Reports, per clip,
the time to the first fall (or the horizon), the fall rate and the env's mean pose error,
over several RSI start times.

Run: .venv/bin/python bench/pd_tracking.py [--clips walk spinkick] [--episodes 8] [--horizon 10]
Last line: one JSON object {clip: {time_to_fall_s, fall_rate, pose_error_m, dtw_cost}}.
"""

import argparse
import json

import gymnasium as gym
import numpy as np

import mimic.envs  # noqa: F401  (registers the mimic/ ids)
from mimic.envs.pd_tracking import reference_actions

DEFAULT_CLIPS = ["walk", "run", "jog", "spinkick", "backflip", "cartwheel", "crawl", "roll"]


def reference_action(env) -> np.ndarray:
    """The normalised action whose PD targets are the reference pose at the next step."""
    u = env.unwrapped
    return reference_actions(u.motion, u._actions, np.array([u._ref.time(u._k + 1)]))[0]


def track(clip: str, episodes: int, horizon: float, seed: int, **env_options) -> dict[str, float]:
    env = gym.make("mimic/HumanoidImitate-v0", motion=clip, horizon=horizon, **env_options)
    times, falls, errors, costs = [], [], [], []
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        steps, terminated, info = 0, False, {}
        while True:
            _, _, terminated, truncated, info = env.step(reference_action(env))
            steps += 1
            if terminated or truncated:
                break
        clip_end = terminated and not info.get("fallen", False) and info.get("valid", True)
        falls.append(float(terminated and not clip_end))
        times.append(steps / env.unwrapped.control_hz)
        errors.append(info["pose_error"])
        costs.append(info["dtw_cost"])
    env.close()
    return {
        "time_to_fall_s": float(np.mean(times)),
        "fall_rate": float(np.mean(falls)),
        "pose_error_m": float(np.mean(errors)),
        "dtw_cost": float(np.mean(costs)),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--clips", nargs="+", default=DEFAULT_CLIPS)
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--horizon", type=float, default=10.0, help="seconds per episode")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    results = {}
    print(f"{'clip':<12} {'time to fall s':>15} {'fall rate':>10} {'pose error m':>13}")
    for clip in args.clips:
        r = track(clip, args.episodes, args.horizon, args.seed)
        results[clip] = r
        print(
            f"{clip:<12} {r['time_to_fall_s']:>15.2f} {r['fall_rate']:>10.2f} "
            f"{r['pose_error_m']:>13.3f}"
        )
    print(json.dumps(results))


if __name__ == "__main__":
    main()
