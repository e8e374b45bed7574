"""Contact softness: what MuJoCo's solref/solimp do to the humanoid's ground contact.

For each setting (env options contact_solref, contact_solimp), in one run:
- penetration under the shipped walk controller (policies/walk.pt, deterministic, 8 episodes
  of 20 s): the deepest ground contact per step with contact (median, 90th percentile, max, mm)
  and the root's height against the reference's (mean, mm);
- the walk controller's own figures on that ground (falls of 8, pose error m): it was trained
  on the soft ground;
- the AMP root-height cue: the mean root height of those steps' AMP features against the
  clip's expert features, in expert standard deviations;
- the first control step after a reference-state start, with the PD targets of the reference
  (bench/pd_tracking.py's open-loop action): the COM's vertical velocity error (m/s);
- open-loop PD tracking (bench/pd_tracking.py) of walk and spinkick: time to fall (s).

Run: .venv/bin/python bench/contact.py [--episodes 8]
Last line: one JSON object {setting: {figure: value}}.
"""

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
import pd_tracking  # noqa: E402

from mimic.envs.amp_features import ExpertTransitions  # noqa: E402
from mimic.learn.env_factory import ActionScaling  # noqa: E402
from mimic.learn.policy import load_policy  # noqa: E402


def setting(solref: tuple[float, float], solimp: tuple[float, float, float]) -> dict:
    return {"contact_solref": solref, "contact_solimp": solimp}


SETTINGS = {
    "soft (0.02, 1; 0.9 0.95)": setting((0.02, 1.0), (0.9, 0.95, 0.001)),  # MuJoCo's default
    "medium (0.01, 1; 0.95 0.99)": setting((0.01, 1.0), (0.95, 0.99, 0.001)),
    "stiff (2/240, 1; 0.99 0.99)": setting((2 / 240, 1.0), (0.99, 0.99, 0.001)),  # the env's
}
WALK_POLICY = Path(__file__).parents[1] / "policies" / "walk.pt"


def deepest_ground_contact(env) -> float:
    """The deepest ground penetration (m, >= 0) of the current state; 0 without contact."""
    u = env.unwrapped
    d = u.data
    deepest = 0.0
    for c in d.contact[: d.ncon]:
        if u._ground in (c.geom1, c.geom2):
            deepest = max(deepest, -float(c.dist))
    return deepest


def walk_under(options: dict, episodes: int, seed: int) -> dict[str, float]:
    cfg, policy, _ = load_policy(WALK_POLICY)
    env = gym.make(cfg.env.id, **{**cfg.env.kwargs.for_evaluation().gym_kwargs(), **options})
    scaling = ActionScaling.for_space(env.action_space, cfg.env.action_scaling)
    u = env.unwrapped
    depths, lag, amp_h, falls, errors = [], [], [], 0, []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        while True:
            with torch.no_grad():
                a = policy.mean_action(torch.as_tensor(obs, dtype=torch.float32)[None])[0]
            obs, _, terminated, truncated, info = env.step(scaling.to_env(a.numpy().astype(float)))
            depth = deepest_ground_contact(env)
            if depth > 0:
                depths.append(depth)
            lag.append(u.simulated_state().root_pos[1] - u.reference_state().root_pos[1])
            amp_h.append(float(info["amp_obs"][0]))
            if terminated or truncated:
                falls += bool(info["fallen"])
                errors.append(info["pose_error"])
                break
    env.close()
    expert = ExpertTransitions(u.motion, u.control_dt, u.local_root_amp).sample(
        20_000, np.random.default_rng(seed)
    )
    mm = 1000.0 * np.asarray(depths)
    return {
        "penetration_median_mm": float(np.median(mm)),
        "penetration_p90_mm": float(np.percentile(mm, 90)),
        "penetration_max_mm": float(mm.max()),
        "root_height_vs_reference_mm": 1000.0 * float(np.mean(lag)),
        "amp_root_height_cue_sigma": float(
            (np.mean(amp_h) - expert[:, 0].mean()) / expert[:, 0].std()
        ),
        "walk_policy_falls": float(falls),
        "walk_policy_pose_error_m": float(np.mean(errors)),
    }


def first_step_com_error(options: dict, starts: int, seed: int) -> float:
    """Mean |COM vertical velocity − the reference's| after one open-loop control step."""
    env = gym.make("mimic/HumanoidImitate-v0", motion="walk", **options)
    u = env.unwrapped
    errs = []
    for i in range(starts):
        env.reset(seed=seed + i)
        env.step(pd_tracking.reference_action(env))
        sim, ref = u.simulated_state(), u.reference_state()
        errs.append(abs(sim.com_vel[1] - ref.com_vel[1]))
    env.close()
    return float(np.mean(errs))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    print(f"MuJoCo {mujoco.__version__}; walk controller {WALK_POLICY.name}, seed {args.seed}")
    results = {}
    for name, options in SETTINGS.items():
        r = walk_under(options, args.episodes, args.seed)
        r["first_step_com_vy_error_mps"] = first_step_com_error(options, 32, args.seed)
        for clip in ("walk", "spinkick"):
            tracked = pd_tracking.track(clip, args.episodes, 10.0, args.seed, **options)
            r[f"pd_tracking_{clip}_time_to_fall_s"] = tracked["time_to_fall_s"]
        results[name] = r
    keys = list(next(iter(results.values())))
    width = max(len(k) for k in keys)
    print(f"{'':<{width}} " + " ".join(f"{n.split()[0]:>9}" for n in results))
    for k in keys:
        print(f"{k:<{width}} " + " ".join(f"{r[k]:>9.3f}" for r in results.values()))
    print(json.dumps(results))


if __name__ == "__main__":
    main()
