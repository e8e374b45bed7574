"""A 200-trial TPE sweep of synthetic jobs with the median pruner, run here by
`mimic sweep run`'s runner (mimic.sweeps.local): what pruning saved.

Prints the trials by state, the steps the runs did against the steps the budget allows
(trials × steps: what the sweep would cost without a pruner), the share saved, the wall
time, and the best objective found. Run (it takes minutes; nice it on a shared machine):
    nice -n 19 .venv/bin/python bench/sweep_pruning.py [--trials 200] [--concurrency 2]
"""

import argparse
import tempfile
import time
from pathlib import Path

from mimic.sweeps.local import run_local, series
from mimic.sweeps.spec import SweepSpec

STEPS = 200


def spec(trials: int, concurrency: int) -> SweepSpec:
    return SweepSpec.model_validate(
        {
            "name": "pruning bench",
            "base": {
                "kind": "synthetic",
                "config": {
                    "steps": STEPS,
                    "work": 100,
                    "checkpoint_every": 50,
                    "rows": 256,
                    "dim": 8,
                    "batch": 16,
                },
            },  # fmt: skip
            "space": {"lr": {"low": 1e-5, "high": 0.05, "log": True}, "batch": [8, 16, 32, 64]},
            "objective": {"metric": "loss", "mode": "last", "direction": "min"},
            "budget": {"trials": trials, "concurrency": concurrency},
            "sampler": {"type": "tpe", "seed": 0, "startup_trials": 10},
            "pruner": {"type": "median", "startup_trials": 5, "warmup_steps": 10},
        }
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--concurrency", type=int, default=2)
    parser.add_argument("--out", type=Path, help="keep the trials' run directories here")
    args = parser.parse_args()
    s = spec(args.trials, args.concurrency)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        t0 = time.perf_counter()
        trials = run_local(s, out, say=lambda _: None)
        wall = time.perf_counter() - t0
        run_steps = sum(max(series(t.run_dir, "loss"), default=0) for t in trials)
    states = [t.record.state for t in trials]
    budget = len(trials) * STEPS
    best = min((t.record.value for t in trials if t.record.value is not None), default=None)
    print(
        f"{len(trials)} trials: " + ", ".join(f"{states.count(k)} {k}" for k in sorted(set(states)))
    )
    print(f"steps run {run_steps:,} of {budget:,} unpruned ({1 - run_steps / budget:.0%} saved)")
    print(f"wall {wall:.0f} s at concurrency {args.concurrency}; best last loss {best:.5g}")


if __name__ == "__main__":
    main()
