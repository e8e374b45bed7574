"""End-to-end training throughput on DeepMimic walk: samples/s of `mimic train` (rollouts and
PPO updates) with the batched sampler, against the training code it replaced, in one run.

The peer is the whole `mimic` package of commit BASE (the last one with the per-slot
sampler), extracted from git and run as it was: in-process slots, one torch thread. Both
paths train configs/deepmimic_walk.yaml as of BASE (the same algorithm and batch) for
`--iterations` iterations, alternating `--repeats` times; the new path changes only the
sampler settings (num_envs, num_workers, torch_threads). A run's rate is counted from its
first metrics row to its last (startup and the first iteration excluded), and so is its CPU
time per sample (all its processes, from /proc), printed beside it: on a loaded machine the
wall-clock rate is mostly the share of the cores a run gets. Prints each run,
the medians, the machine's load average, and last one JSON line.

    .venv/bin/python bench/learn_throughput.py [--iterations 8] [--repeats 2]
        [--num-envs 32] [--workers 2] [--threads 1]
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

BASE = "4eac4d4"  # the per-slot sampler, with the one-policy-module fix
REPO = Path(__file__).resolve().parents[1]
CONFIG = "configs/deepmimic_walk.yaml"


def extract_base(dest: Path) -> Path:
    tar = subprocess.run(
        ["git", "-C", str(REPO), "archive", BASE, "mimic", "motions", CONFIG],
        check=True,
        capture_output=True,
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as f:
        f.extractall(dest, filter="data")
    return dest


def tree_cpu(pid: int) -> float:
    """CPU seconds (user + system) of a process and all its descendants, from /proc."""
    tick, total, stack = os.sysconf("SC_CLK_TCK"), 0.0, [pid]
    while stack:
        p = stack.pop()
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
            for task in Path(f"/proc/{p}/task").iterdir():
                stack += [int(c) for c in (task / "children").read_text().split()]
        except (FileNotFoundError, ProcessLookupError):
            pass
    return total


def train_rate(
    code: Path, cfg: Path, out: Path, overrides: list[str], iterations: int
) -> dict[str, float]:
    sets = [a for kv in overrides for a in ("--set", kv)]
    cmd = [sys.executable, "-m", "mimic.cli", "train", str(cfg), "--out", str(out), "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(code)}
    proc = subprocess.Popen([*cmd, *sets], env=env, cwd=code, stdout=subprocess.DEVNULL)
    metrics, cpu = out / "metrics.jsonl", {}
    while proc.poll() is None:  # the CPU of all its processes at its first and last row
        rows = len(metrics.read_text().splitlines()) if metrics.exists() else 0
        if rows in (1, iterations) and rows not in cpu:
            cpu[rows] = tree_cpu(proc.pid)
        time.sleep(0.05)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited with {proc.returncode}")
    rows = [json.loads(line) for line in metrics.read_text().splitlines()]
    first, last = rows[0], rows[-1]
    samples = last["samples"] - first["samples"]
    later = rows[1:]
    collect = sum(r["iteration_samples"] / r["samples_per_s"] for r in later)
    total = sum(r["iteration_s"] for r in later)
    return {"samples_per_s": samples / (last["wall_time"] - first["wall_time"]),
            "rollout_s": collect / len(later), "update_s": (total - collect) / len(later),
            "cpu_us_per_sample": (cpu[iterations] - cpu[1]) / samples * 1e6}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1, help="torch threads of the learner")
    args = ap.parse_args()
    new = [f"rollout.num_envs={args.num_envs}", f"rollout.num_workers={args.workers}",
           f"torch_threads={args.threads}"]  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = extract_base(tmp / "base")
        doc = yaml.safe_load((base / CONFIG).read_text())
        doc.update(iterations=args.iterations, eval_every=0, eval_episodes=0,
                   checkpoint_every=10**6, max_wall_time_s=None)  # fmt: skip
        cfg = tmp / "walk.yaml"
        cfg.write_text(yaml.safe_dump(doc))
        r = doc["rollout"]
        print(f"DeepMimic walk, {r['samples_per_iter']} samples/iteration, "
              f"{args.iterations} iterations per run; new: {' '.join(new)}")  # fmt: skip
        load_before = os.getloadavg()
        runs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
        for k in range(args.repeats):
            for name, code, sets in (("old", base, []), ("new", REPO, new)):
                fig = train_rate(code, cfg, tmp / f"{name}{k}", sets, args.iterations)
                runs[name].append(fig)
                print(f"  {name} run {k}: {fig['samples_per_s']:7.0f} samples/s "
                      f"(rollout {fig['rollout_s']:.2f} s + update {fig['update_s']:.2f} s "
                      f"per iteration; CPU {fig['cpu_us_per_sample']:.0f} us/sample)")  # fmt: skip
        load_after = os.getloadavg()

    def median(name: str, key: str) -> float:
        return statistics.median(f[key] for f in runs[name])

    old, fast = median("old", "samples_per_s"), median("new", "samples_per_s")
    old_cpu, new_cpu = median("old", "cpu_us_per_sample"), median("new", "cpu_us_per_sample")
    print(f"per-slot sampler, 8 envs in-process, 1 torch thread (commit {BASE}): "
          f"{old:7.0f} /s, CPU {old_cpu:.0f} us/sample")  # fmt: skip
    print(f"batched sampler, {' '.join(new)}: {fast:7.0f} /s ({fast / old:.2f}x), "
          f"CPU {new_cpu:.0f} us/sample")  # fmt: skip
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} "
          f"({os.cpu_count()} cores)")  # fmt: skip
    print(json.dumps({"new_samples_per_s": round(fast, 1), "old_samples_per_s": round(old, 1),
                      "ratio": round(fast / old, 3), "new_cpu_us_per_sample": round(new_cpu),
                      "old_cpu_us_per_sample": round(old_cpu),
                      "load_average": round(load_after[0], 2), "new_settings": new}))  # fmt: skip


if __name__ == "__main__":
    main()
