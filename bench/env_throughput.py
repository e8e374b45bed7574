"""Env throughput: mimic/HumanoidImitate-v0 against its physics bound and pybullet's DeepMimic.

Prints, from one run on one machine, env steps per second of
1. HumanoidImitate-v0 on the walk clip, uniform random actions, one process (resets included);
2. the raw physics bound: MuJoCo's mj_step rate on the very states and controls of run 1,
   divided by the substeps per env step (8);
3. the same env in a 2-worker gymnasium AsyncVectorEnv;
4. pybullet 3.2.7's DeepMimic walk env (30 Hz policy, 8 substeps of 1/240 s, random actions
   within its action bounds), built directly because pybullet_envs/__init__ imports old gym;
5. the batched env (mimic/envs/vector.py, `--num-envs` characters in one process) with each
   of `--threads` MuJoCo threads, against its physics bound: mujoco.rollout of the same model
   from the very states and controls of that run (N slots × 8 substeps per env step, nothing
   else), on the same number of threads; once with uniform random actions (a fall every ~24
   steps: resets dominate) and once with `--policy`'s mean actions (policies/walk.pt: a
   trained policy's long episodes, what a training run steps), recorded closed loop first and
   replayed, so that no forward is timed;
and the ratios the targets are stated in, with the parallel speed-up two processes of plain
Python work get at the same time (shared machines rarely offer both cores). The load average
comes first: other work on the machine moves every figure.
Run: .venv/bin/python bench/env_throughput.py
"""

import argparse
import os
import sys
import time
import types

import gymnasium as gym
import mujoco
import mujoco.rollout
import numpy as np

import mimic.envs  # noqa: F401  (registers the ids)
from mimic.envs import IMITATE_ID


def imitate_single(steps: int, seed: int) -> tuple[float, list]:
    env = gym.make(IMITATE_ID, motion="walk").unwrapped
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    recorded = []  # (qpos, qvel, ctrl) at the start of each step's physics, for the bound
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - t0
    # Replay for the physics bound: the same distribution of states (one episode in each).
    env.reset(seed=seed)
    for a in actions:
        recorded.append((env.data.qpos.copy(), env.data.qvel.copy(), env._actions.hinge_targets(a)))
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / elapsed, recorded, env


def physics_bound(env, recorded: list) -> tuple[float, float]:
    """mj_step/s over the recorded states, and the env steps/s it allows."""
    m, d = env.model, mujoco.MjData(env.model)
    total = 0.0
    for qpos, qvel, ctrl in recorded:
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=env.substeps)
        total += time.perf_counter() - t0
    rate = len(recorded) * env.substeps / total
    return rate, rate / env.substeps


def imitate_vector(steps: int, workers: int, seed: int) -> float:
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(IMITATE_ID, motion="walk") for _ in range(workers)],
        autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
    )
    envs.reset(seed=seed)
    envs.action_space.seed(seed)
    n = steps // workers
    t0 = time.perf_counter()
    for _ in range(n):
        envs.step(envs.action_space.sample())
    elapsed = time.perf_counter() - t0
    envs.close()
    return n * workers / elapsed


def policy_actions(path: str, num_envs: int, n: int, seed: int) -> list[np.ndarray]:
    """A trained policy's mean actions on the batched env from `seed`, closed loop: replayed
    open loop from the same seed they give the same states (the env is deterministic), so the
    timed run has a trained policy's episodes and falls without its forwards."""
    import torch

    from mimic.learn.acting import batched_means
    from mimic.learn.policy import load_policy

    cfg, policy, _ = load_policy(path)
    kwargs = cfg.env.kwargs.gym_kwargs()
    envs = gym.make_vec(IMITATE_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        **kwargs)  # fmt: skip
    obs, _ = envs.reset(seed=seed)
    actions = []
    with torch.inference_mode():
        for _ in range(n):
            actions.append(batched_means(policy, obs))
            obs = envs.step(actions[-1])[0]
    envs.close()
    return actions, kwargs


def imitate_batched(
    steps: int, num_envs: int, nthread: int, seed: int, policy: str | None = None
) -> tuple[float, list]:
    """Env steps/s of the batched env (all slots' steps count) under random actions or a
    policy's, and per step the slots' mjSTATE_FULLPHYSICS states and controls at the start of
    its physics, for the bound."""
    n = max(1, steps // num_envs)
    actions, kwargs = policy_actions(policy, num_envs, n, seed) if policy else (None, {})
    envs = gym.make_vec(IMITATE_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        nthread=nthread, **kwargs)  # fmt: skip
    envs.reset(seed=seed)
    envs.action_space.seed(seed)
    actions = actions or [envs.action_space.sample() for _ in range(n)]
    t0 = time.perf_counter()
    for a in actions:
        envs.step(a)
    elapsed = time.perf_counter() - t0
    model, scratch = envs.engine.model, mujoco.MjData(envs.engine.model)
    spec, full = mujoco.mjtState.mjSTATE_INTEGRATION, mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(model, full)

    def physics_state(row):
        out = np.empty(size)
        mujoco.mj_setState(model, scratch, row, spec)
        mujoco.mj_getState(model, scratch, out, full)
        return out

    targets = envs.engine._actions.hinge_targets
    envs.reset(seed=seed)
    recorded = []
    for a in actions:
        state = np.stack([physics_state(row) for row in envs.batch.state])
        recorded.append((state, np.stack([targets(x) for x in a])))
        envs.step(a)
    envs.close()
    return n * num_envs / elapsed, recorded, model


def rollout_bound(model, recorded: list, nthread: int, substeps: int) -> float:
    """Env steps/s of mujoco.rollout alone over the recorded states: one call per env step."""
    n = recorded[0][0].shape[0]
    data = [mujoco.MjData(model) for _ in range(max(1, nthread))]
    total = 0.0
    with mujoco.rollout.Rollout(nthread=nthread if nthread > 1 else 0) as pool:
        for state, ctrl in recorded:
            control = np.repeat(ctrl[:, None, :], substeps, axis=1)
            t0 = time.perf_counter()
            pool.rollout([model] * n, data, state, control, nstep=substeps)
            total += time.perf_counter() - t0
    return len(recorded) * n / total


def _busy(n: int) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def parallel_capacity(n: int = 3_000_000) -> float:
    """How many times one process's throughput two processes of plain Python work get now:
    the ceiling for any 2-worker speed-up on this machine at this load."""
    import multiprocessing as mp

    one = _busy(n)
    t0 = time.perf_counter()
    with mp.get_context("fork").Pool(2) as pool:
        pool.map(_busy, [n, n])
    return 2 * one / (time.perf_counter() - t0)


def pybullet_walk(steps: int, seed: int) -> float:
    # pybullet_envs/__init__.py imports the old gym: stand in a bare package module.
    import importlib.util

    import pybullet_data
    from pybullet_utils.arg_parser import ArgParser

    spec = importlib.util.find_spec("pybullet_envs")
    pkg = types.ModuleType("pybullet_envs")
    pkg.__path__ = list(spec.submodule_search_locations)
    sys.modules["pybullet_envs"] = pkg
    from pybullet_envs.deep_mimic.env.pybullet_deep_mimic_env import PyBulletDeepMimicEnv

    args = ArgParser()
    args.load_file(
        os.path.join(pybullet_data.getDataPath(), "args", "run_humanoid3d_walk_args.txt")
    )
    stdout = sys.stdout
    sys.stdout = open(os.devnull, "w")  # the env prints on every reset
    try:
        env = PyBulletDeepMimicEnv(args, enable_draw=False, time_step=1.0 / 240.0)
        low = np.asarray(env.build_action_bound_min(-1))
        high = np.asarray(env.build_action_bound_max(-1))
        rng = np.random.default_rng(seed)
        actions = rng.uniform(low, high, size=(steps, len(low)))
        t0 = time.perf_counter()
        for a in actions:  # the step of pybullet_envs' HumanoidDeepBulletEnv, 30 Hz policy
            env.calc_reward(-1)
            env.set_action(-1, a)
            for _ in range(8):
                env.update(1.0 / 240.0)
            env.record_state(-1)
            if env.is_episode_end():
                env.reset()
        elapsed = time.perf_counter() - t0
    finally:
        sys.stdout.close()
        sys.stdout = stdout
    return steps / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-envs", type=int, default=16, help="slots of the batched env")
    parser.add_argument("--threads", default="1,2", help="MuJoCo threads of the batched env")
    parser.add_argument(
        "--policy", default="policies/walk.pt", help="the batched env's second run acts with it"
    )
    args = parser.parse_args()
    print(
        f"cores: {os.cpu_count()}, load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )

    single, recorded, env = imitate_single(args.steps, args.seed)
    step_rate, bound = physics_bound(env, recorded)
    vector = imitate_vector(args.steps, 2, args.seed)
    bullet = pybullet_walk(args.steps, args.seed)
    capacity = parallel_capacity()

    rows = [
        ("HumanoidImitate-v0, walk, random actions, 1 process", single),
        (f"physics bound: mj_step {step_rate:,.0f}/s / {env.substeps} substeps", bound),
        ("HumanoidImitate-v0, AsyncVectorEnv, 2 workers", vector),
        ("pybullet 3.2.7 DeepMimic walk (30 Hz, 8 x 1/240 s)", bullet),
    ]
    print(f"{'env steps per second':<58}{'':>10}")
    for name, value in rows:
        print(f"{name:<58}{value:>10,.0f}")
    print()
    print(f"one process / pybullet            {single / bullet:6.2f}x   (target >= 4)")
    print(f"env time / physics time           {bound / single:6.2f}    (target <= 1.25)")
    print(f"2-worker vector / one process     {vector / single:6.2f}x   (target >= 1.8)")
    print(f"2 processes of plain Python work  {capacity:6.2f}x   (what the machine allows now)")
    print()
    print(
        f"batched env, {args.num_envs} slots        env steps/s   rollout bound   env/bound"
        "   / 1 process"
    )
    for policy in (None, args.policy):
        print(f"  actions: {policy or 'uniform random'}")
        for nthread in (int(x) for x in args.threads.split(",")):
            rate, states, model = imitate_batched(
                args.steps, args.num_envs, nthread, args.seed, policy
            )
            bound = rollout_bound(model, states, nthread, env.substeps)
            print(
                f"  nthread {nthread:<2}                  {rate:11,.0f}   {bound:13,.0f}"
                f"   {rate / bound:9.2f}   {rate / single:10.2f}x"
            )
    print(f"load average now: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
