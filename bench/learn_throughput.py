"""Learner throughput: rollout samples/s on the DeepMimic walk env (in-process vs worker
processes), and the time of one PPO update (4096 samples, 1024-512 networks) on the CPU
and, where torch sees one, on CUDA. Prints figures and the ratios measured in this run.

    .venv/bin/python bench/learn_throughput.py [--samples 4096] [--workers 2]
"""

import argparse
import time

import torch

from mimic.learn.config import PPOConfig, TrainConfig
from mimic.learn.networks import ValueFunction
from mimic.learn.policy import spec_for_run
from mimic.learn.ppo import PPO
from mimic.learn.rollout import RolloutWorkers

ENV = {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk"}, "action_scaling": "none"}


def rollout_rate(cfg: TrainConfig, workers: int, samples: int) -> tuple[float, object]:
    spec, _ = spec_for_run(cfg)
    policy = spec.build()
    with RolloutWorkers(
        cfg.env.id, cfg.env.kwargs, "none", 0, 8, workers, spec, ["amp_obs"]
    ) as pool:
        pool.collect(policy, 0, 256, 1.0)  # warm-up: imports, first resets
        t0 = time.perf_counter()
        batch = pool.collect(policy, 1, samples, 1.0)
        return len(batch) / (time.perf_counter() - t0), batch


def update_time(cfg: TrainConfig, batch, device: str, repeats: int = 3) -> float:
    spec, _ = spec_for_run(cfg)
    policy = spec.build()
    value = ValueFunction(spec.obs_dim, [1024, 512], "relu", policy.obs_norm)
    policy.to(device)
    value.to(device)
    ppo = PPO(policy, value, PPOConfig())
    gen = torch.Generator().manual_seed(0)
    ppo.update(batch, gen)  # warm-up
    if device == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(repeats):
        ppo.update(batch, gen)
    if device == "cuda":
        torch.cuda.synchronize()
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=4096)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1, help="torch threads of the learner")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = TrainConfig.model_validate({"env": ENV})
    local, batch = rollout_rate(cfg, 0, args.samples)
    print(f"rollout, 8 envs in-process:          {local:8.0f} samples/s")
    if args.workers:
        pooled, _ = rollout_rate(cfg, args.workers, args.samples)
        print(
            f"rollout, 8 envs on {args.workers} worker processes: {pooled:8.0f} samples/s "
            f"({pooled / local:.2f}x in-process)"
        )
    cpu = update_time(cfg, batch, "cpu")
    print(f"PPO update, {len(batch)} samples, CPU ({args.threads} thread): {cpu:6.2f} s")
    if torch.cuda.is_available():
        gpu = update_time(cfg, batch, "cuda")
        name = torch.cuda.get_device_name()
        print(
            f"PPO update, {len(batch)} samples, CUDA ({name}): {gpu:6.3f} s "
            f"({cpu / gpu:.1f}x faster than the CPU)"
        )


if __name__ == "__main__":
    main()
