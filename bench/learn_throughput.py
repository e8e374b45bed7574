"""End-to-end training throughput on DeepMimic walk: samples/s of `mimic train` (rollouts and
PPO updates) with the batched sampler, against the training code it replaced, in one run.

The peer is the whole `mimic` package of commit BASE (the last one with the per-slot
sampler), extracted from git and run as it was: in-process slots, one torch thread. Both
paths train configs/deepmimic_walk.yaml as of BASE (the same algorithm and batch) for
`--iterations` iterations, alternating `--repeats` times; the new path changes only the
sampler settings (num_envs, num_workers, torch_threads). A run's rate is counted from its
second metrics row to its last (startup and the first iteration excluded). Prints each run,
the medians, the machine's load average, and last one JSON line.

    .venv/bin/python bench/learn_throughput.py [--iterations 8] [--repeats 2]
        [--num-envs 32] [--workers 2] [--threads 2]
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


def train_rate(code: Path, cfg: Path, out: Path, overrides: list[str]) -> dict[str, float]:
    sets = [a for kv in overrides for a in ("--set", kv)]
    cmd = [sys.executable, "-m", "mimic.cli", "train", str(cfg), "--out", str(out), "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(code)}
    subprocess.run([*cmd, *sets], check=True, env=env, cwd=code, stdout=subprocess.DEVNULL)
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    first, last = rows[0], rows[-1]
    rate = (last["samples"] - first["samples"]) / (last["wall_time"] - first["wall_time"])
    later = rows[1:]
    collect = sum(r["iteration_samples"] / r["samples_per_s"] for r in later)
    total = sum(r["iteration_s"] for r in later)
    return {"samples_per_s": rate, "rollout_s": collect / len(later),
            "update_s": (total - collect) / len(later)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2, help="torch threads of the learner")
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
                fig = train_rate(code, cfg, tmp / f"{name}{k}", sets)
                runs[name].append(fig)
                print(f"  {name} run {k}: {fig['samples_per_s']:7.0f} samples/s "
                      f"(rollout {fig['rollout_s']:.2f} s + update {fig['update_s']:.2f} s "
                      "per iteration)")  # fmt: skip
        load_after = os.getloadavg()
    old = statistics.median(f["samples_per_s"] for f in runs["old"])
    fast = statistics.median(f["samples_per_s"] for f in runs["new"])
    print(f"per-slot sampler, 8 envs in-process, 1 torch thread (commit {BASE}): {old:7.0f} /s")
    print(f"batched sampler, {' '.join(new)}: {fast:7.0f} /s ({fast / old:.2f}x)")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} "
          f"({os.cpu_count()} cores)")  # fmt: skip
    print(json.dumps({"new_samples_per_s": round(fast, 1), "old_samples_per_s": round(old, 1),
                      "ratio": round(fast / old, 3), "load_average": round(load_after[0], 2),
                      "new_settings": new}))  # fmt: skip


if __name__ == "__main__":
    main()
