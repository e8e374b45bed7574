"""MuJoCo Warp against MuJoCo's C engine on the humanoid env's model, on Warp's CPU device.

The GPU path's physics checked without a GPU: N worlds start from the same
reference-state starts of mimic/HumanoidImitate-v0 (walk, RSI) and take the same actions
(the reference's PD targets, mimic/envs/pd_tracking.py, plus noise), 8 physics steps per
control step, in MJWarp (`mujoco_warp.step` over all worlds) and in MuJoCo C (`mj_step` per
world). After each control step it compares qpos and qvel, and the env's observation and
imitation reward computed from each engine's state (the C env's reference step, so only the
physics differs). Prints the largest differences by control step, then one JSON line.

Needs the optional extra: `.venv/bin/pip install -e '.[gpu]'` (`make warp-parity` does both);
the first run compiles Warp's CPU kernels (about 2 minutes here, cached afterwards).

    .venv/bin/python bench/warp_parity.py [--worlds 4] [--steps 30] [--noise 0.05]
"""

import argparse
import json
import time
from importlib.metadata import version

import gymnasium as gym
import mujoco
import numpy as np

import mimic.envs  # noqa: F401  (registers the mimic/ ids)
from mimic.envs.pd_tracking import reference_actions
from mimic.envs.reward import imitation_reward


def derived(env, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, float]:
    """The env's observation and imitation reward at this step, from a state given by
    (qpos, qvel); the env's own physics state is put back afterwards."""
    u = env.unwrapped
    m, d = u.model, u.data
    saved = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, saved, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    u._sim.read(d)
    obs = u._observation()
    reward, _ = imitation_reward(u._imitation_errors(), u.reward_weights)
    mujoco.mj_setState(m, d, saved, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    u._sim.read(d)
    return obs, reward


def main() -> None:
    import mujoco_warp as mjw
    import warp as wp

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=4)
    p.add_argument("--steps", type=int, default=30, help="control steps (8 physics steps each)")
    p.add_argument("--noise", type=float, default=0.05, help="uniform action noise")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    envs = [gym.make("mimic/HumanoidImitate-v0", motion="walk") for _ in range(args.worlds)]
    for i, env in enumerate(envs):
        env.reset(seed=args.seed + i)
    u0 = envs[0].unwrapped
    m = u0.model
    plans = []
    for env in envs:
        u = env.unwrapped
        times = u._ref.time(0) + np.arange(1, args.steps + 1) * u.control_dt
        plan = reference_actions(u.motion, u._actions, times)
        plans.append(plan + rng.uniform(-args.noise, args.noise, plan.shape))

    wp.init()
    started = time.perf_counter()
    with wp.ScopedDevice("cpu"):
        wm = mjw.put_model(m)
        wd = mjw.put_data(m, u0.data, nworld=args.worlds)
        wd.qpos.assign(np.stack([e.unwrapped.data.qpos for e in envs]))
        wd.qvel.assign(np.stack([e.unwrapped.data.qvel for e in envs]))
        ctrl = np.empty((args.worlds, m.nu))
        rows = []
        for k in range(args.steps):
            for i, env in enumerate(envs):
                env.unwrapped._actions.write_targets(plans[i][k], ctrl[i])
            wd.ctrl.assign(ctrl)
            for _ in range(u0.substeps):
                mjw.step(wm, wd)
            wp.synchronize()
            q_w, v_w = wd.qpos.numpy(), wd.qvel.numpy()
            dq = dv = do = dr = 0.0
            for i, env in enumerate(envs):
                obs, reward, *_ = env.step(plans[i][k])
                d = env.unwrapped.data
                dq = max(dq, float(np.abs(q_w[i] - d.qpos).max()))
                dv = max(dv, float(np.abs(v_w[i] - d.qvel).max()))
                obs_w, reward_w = derived(env, q_w[i], v_w[i])
                obs_c, reward_c = derived(env, d.qpos.copy(), d.qvel.copy())
                do = max(do, float(np.abs(obs_w - obs_c).max()))
                dr = max(dr, abs(reward_w - reward_c))
            rows.append({"step": k + 1, "qpos": dq, "qvel": dv, "observation": do, "reward": dr})
    seconds = time.perf_counter() - started
    print(
        f"MuJoCo {mujoco.__version__}, MuJoCo Warp {version('mujoco-warp')}, "
        f"Warp {wp.__version__} on its CPU device; {args.worlds} worlds, walk, RSI seeds "
        f"{args.seed}..{args.seed + args.worlds - 1}; {seconds:.0f} s (compile included)"
    )
    print(f"{'control step':>12} {'|dqpos|':>10} {'|dqvel|':>10} {'|dobs|':>10} {'|dreward|':>10}")
    for r in rows:
        if r["step"] in (1, 2, 5, 10, 20, 30) or r["step"] == len(rows):
            print(
                f"{r['step']:>12} {r['qpos']:>10.2e} {r['qvel']:>10.2e} "
                f"{r['observation']:>10.2e} {r['reward']:>10.2e}"
            )
    print(json.dumps({"seconds": seconds, "rows": rows}))


if __name__ == "__main__":
    main()
