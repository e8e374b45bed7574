"""End-to-end training throughput on DeepMimic walk: samples/s of the training loop (rollouts
and PPO updates) on the batched-env sampler, against the sampler it replaced, in one run.

The old path is the whole `mimic` package of commit BASE (8 slots in the learner's process,
one env per slot), extracted from git and run as it was; the new one is this tree. Each
trains its own configs/deepmimic_walk.yaml (the same algorithm, batch and seed; the new one
also says how many MuJoCo threads), in a child process, for `--iterations` iterations,
alternating `--repeats` times. Per sample, the first iteration (startup, compilation) excluded,
each run reports: env (the env's step and reset calls), forward (the policy's batched
forwards), bookkeeping (the rest of the rollout: noise, shared arrays, episode ends), update
(the learner's update), other (normaliser, metrics), and idle (the cores' time that no process
of the run used). This tree times its parts itself, inside its rollout processes too (the
time/* metrics, mimic/learn/train.py): env, forward and bookkeeping are then core time summed
over the processes, which run at once. The old path is timed from outside and in its one
process. Beside them the update's floor: its matrix products at torch's own rate for the same
shapes, measured in the same child (update_floor). Prints the load average first, each run,
the medians, and last one JSON line.

    .venv/bin/python bench/learn_throughput.py [--iterations 8] [--repeats 2] [--samples N]
        [--new-set rollout.num_envs=16 ...]
"""

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import yaml

BASE = "1f307c3"  # the sampler before the batched env: a batched forward over one env per slot
REPO = Path(__file__).resolve().parents[1]
CONFIG = "configs/deepmimic_walk.yaml"
PARTS = ("env", "forward", "bookkeeping", "update", "other", "idle")
# metrics.jsonl's time/* of the parts (mimic/learn/train.py timing_metrics)
TIMED = {"env": "env", "forward": "forward", "bookkeeping": "sampler", "update": "update",
         "other": "other", "idle": "idle"}  # fmt: skip


def extract_base(dest: Path) -> Path:
    tar = subprocess.run(
        ["git", "-C", str(REPO), "archive", BASE, "mimic", "motions", CONFIG],
        check=True,
        capture_output=True,
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as f:
        f.extractall(dest, filter="data")
    return dest


def child(config: Path, iterations: int) -> None:
    """Train in this process with the `mimic` on PYTHONPATH, timing each part; print JSON."""
    import gymnasium as gym

    import mimic.learn.env_slots as slots
    from mimic.learn.config import TrainConfig
    from mimic.learn.train import Trainer
    from mimic.runs.rundir import RunDir

    spent = dict.fromkeys(("env", "forward", "collect", "update"), 0.0)

    def timed(fn, part):
        def call(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[part] += time.perf_counter() - t0

        return call

    class TimedEnv(gym.Wrapper):  # the old path: one env per slot
        step = timed(gym.Wrapper.step, "env")
        reset = timed(gym.Wrapper.reset, "env")

    make_env = slots.make_env
    slots.make_env = lambda *a, **k: TimedEnv(make_env(*a, **k))
    try:  # the forwards: in mimic.learn.acting since it was split from env_slots
        import mimic.learn.acting as forwards
    except ImportError:
        forwards = slots
    forwards.batched_means = timed(forwards.batched_means, "forward")
    try:  # the new path: one batched env per group
        from mimic.envs.vector import HumanoidVectorEnv

        HumanoidVectorEnv.step = timed(HumanoidVectorEnv.step, "env")
        HumanoidVectorEnv.reset = timed(HumanoidVectorEnv.reset, "env")
    except ImportError:
        pass

    cfg = TrainConfig.model_validate(yaml.safe_load(config.read_text()))
    with tempfile.TemporaryDirectory() as run:
        trainer = Trainer(cfg, RunDir(Path(run)))
        trainer.sampler.collect = timed(trainer.sampler.collect, "collect")
        trainer.learner.update = timed(trainer.learner.update, "update")
        try:
            trainer.step()  # startup and compilation, not counted
            for k in spent:
                spent[k] = 0.0
            samples, wall0, cpu0 = trainer.samples, time.perf_counter(), time.process_time()
            rows = [trainer.step() for _ in range(iterations - 1)]
            wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
            samples = trainer.samples - samples
            floor = update_floor(trainer)
        finally:
            trainer.close()
    us = 1e6 / samples
    if "time/env_us" in rows[0]:  # the tree times its own parts, in its worker processes too

        def per_sample(key: str) -> float:
            return sum(r[key] * r["iteration_samples"] for r in rows) / samples

        parts = {p: per_sample(f"time/{k}_us") for p, k in TIMED.items()}
        cpu_us = len(os.sched_getaffinity(0)) * wall * us - parts["idle"]
    else:
        parts = {
            "env": spent["env"] * us,
            "forward": spent["forward"] * us,
            "bookkeeping": (spent["collect"] - spent["env"] - spent["forward"]) * us,
            "update": spent["update"] * us,
            "other": (wall - spent["collect"] - spent["update"]) * us,
            "idle": (len(os.sched_getaffinity(0)) * wall - cpu) * us,
        }
        cpu_us = cpu * us
    print(json.dumps({"samples_per_s": samples / wall, "cpu_us_per_sample": cpu_us,
                      "update_floor": floor, **parts}))  # fmt: skip


def update_floor(trainer) -> float:
    """The update's floor in µs per sample: the matrix products of one PPO update (forward and
    backward of actor and critic over every sample, and the critic's values of obs and next
    obs for the returns) at torch's own rate for those shapes on this CPU, measured now with
    the update's threads."""
    import torch

    def shapes(net):
        return [(m.in_features, m.out_features) for m in net.modules()
                if isinstance(m, torch.nn.Linear)]  # fmt: skip

    actor, critic = shapes(trainer.policy), shapes(trainer.value)
    flops = 6 * sum(i * o for i, o in actor) + (6 + 4) * sum(i * o for i, o in critic)
    rows = trainer.cfg.algo.minibatch_size
    torch.set_num_threads(trainer.cfg.torch_threads)
    mats = [(torch.randn(rows, i), torch.randn(i, o)) for i, o in actor + critic]
    for x, w in mats:  # warm
        x @ w
    reps, t0 = 50, time.perf_counter()
    for _ in range(reps):
        for x, w in mats:
            x @ w
    rate = reps * sum(2 * rows * w.shape[0] * w.shape[1] for _, w in mats)
    rate /= time.perf_counter() - t0
    return flops / rate * 1e6


def run_child(code: Path, cfg: Path, iterations: int) -> dict[str, float]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(cfg), str(iterations)]
    env = {**os.environ, "PYTHONPATH": str(code)}
    out = subprocess.run(cmd, env=env, cwd=code, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def write_config(src: Path, dest: Path, samples: int | None, sets: list[str]) -> None:
    doc = yaml.safe_load(src.read_text())
    doc.update(eval_every=0, eval_episodes=0, max_wall_time_s=None)
    if samples:
        doc["rollout"]["samples_per_iter"] = samples
    for item in sets:
        key, value = item.split("=", 1)
        *path, last = key.split(".")
        node = doc
        for k in path:
            node = node.setdefault(k, {})
        node[last] = yaml.safe_load(value)
    dest.write_text(yaml.safe_dump(doc))


def main() -> None:
    if sys.argv[1:2] == ["--child"]:
        child(Path(sys.argv[2]), int(sys.argv[3]))
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--samples", type=int, default=None, help="samples_per_iter of both")
    ap.add_argument("--new-set", action="append", default=[], help="KEY=VALUE, new path only")
    args = ap.parse_args()
    load_before = os.getloadavg()
    print(f"load average {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f} "
          f"({os.cpu_count()} cores)")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = extract_base(tmp / "base")
        paths = {"old": (base, tmp / "old.yaml"), "new": (REPO, tmp / "new.yaml")}
        for name, (code, cfg) in paths.items():
            write_config(code / CONFIG, cfg, args.samples, args.new_set if name == "new" else [])
        print(f"DeepMimic walk, {args.iterations} iterations per run (the first not counted); "
              f"old: commit {BASE}; new: this tree {' '.join(args.new_set)}")  # fmt: skip
        runs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
        for k in range(args.repeats):
            for name, (code, cfg) in paths.items():
                fig = run_child(code, cfg, args.iterations)
                runs[name].append(fig)
                parts = ", ".join(f"{p} {fig[p]:.0f}" for p in PARTS)
                print(f"  {name} run {k}: {fig['samples_per_s']:7.0f} samples/s; per sample (us): "
                      f"{parts}; CPU {fig['cpu_us_per_sample']:.0f}; update floor "
                      f"{fig['update_floor']:.0f}")  # fmt: skip
    load_after = os.getloadavg()

    def median(name: str, key: str) -> float:
        return statistics.median(f[key] for f in runs[name])

    old, new = median("old", "samples_per_s"), median("new", "samples_per_s")
    breakdown = {
        name: {p: round(median(name, p), 1) for p in (*PARTS, "cpu_us_per_sample", "update_floor")}
        for name in runs
    }
    print(f"old (commit {BASE}): {old:7.0f} samples/s; new: {new:7.0f} samples/s "
          f"({new / old:.2f}x); load average after {load_after[0]:.2f}")  # fmt: skip
    print(json.dumps({"new_samples_per_s": round(new, 1), "old_samples_per_s": round(old, 1),
                      "ratio": round(new / old, 3), "breakdown": breakdown,
                      "breakdown_unit": "us per sample", "load_average": [
                          round(load_before[0], 2), round(load_after[0], 2)],
                      "new_settings": args.new_set}))  # fmt: skip


if __name__ == "__main__":
    main()
