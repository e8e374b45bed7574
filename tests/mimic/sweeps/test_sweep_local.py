"""`mimic sweep run FILE --out DIR`: the trials run here as `mimic job run` processes; a
trial the pruner stops is SIGTERMed, checkpoints, and resumes to the end afterwards."""

import json
import subprocess
import sys

import yaml

from mimic.runs.rundir import RunDir

MIMIC = [sys.executable, "-c", "import sys; from mimic.cli import main; sys.exit(main())"]
STEPS = 300
SWEEP = {
    "name": "local",
    "base": {
        "kind": "synthetic",
        "config": {
            "steps": STEPS,
            "work": 200,
            "checkpoint_every": 1000,
            "rows": 256,
            "dim": 8,
            "batch": 16,
        },
    },  # fmt: skip
    # the first point converges; the second (a tiny step size) lags it at every step
    "space": {"lr": [0.05, 0.00001]},
    "objective": {"metric": "loss", "mode": "last", "direction": "min"},
    "budget": {"trials": 2, "concurrency": 1},
    "sampler": {"type": "grid"},
    "pruner": {"type": "median", "startup_trials": 1},
}


def test_a_local_sweep_prunes_the_laggard_which_keeps_a_checkpoint_and_resumes(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(SWEEP))
    out = tmp_path / "out"
    run = subprocess.run([*MIMIC, "sweep", "run", str(path), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    summary = json.loads((out / "sweep.json").read_text())
    first, second = summary["trials"]
    assert first["state"] == "complete" and first["params"] == {"lr": 0.05}
    assert first["value"] < 1.0 and summary["best"] == 0
    assert second["state"] == "pruned" and 1 <= second["pruned_step"] < STEPS
    run_dir = RunDir(second["run_dir"])
    ckpt = run_dir.latest_checkpoint()
    # SIGTERMed after the decision at pruned_step: it saved where it stood, short of the end
    assert ckpt is not None
    assert second["pruned_step"] <= int(ckpt.stem.split("_")[1]) < STEPS
    assert run_dir.read_result() is None  # stopped, not finished
    resumed = subprocess.run([*MIMIC, "job", "run", str(run_dir.path)], capture_output=True,
                             text=True, timeout=300)  # fmt: skip
    assert resumed.returncode == 0, resumed.stdout
    assert [r["step"] for r in run_dir.read_metrics()] == list(range(1, STEPS + 1))
    assert run_dir.read_result()["steps"] == STEPS


def test_check_refuses_a_range_leaving_the_schema_at_its_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**SWEEP, "space": {"lr": {"low": 0.1, "high": 3.0}},
                                    "sampler": {"type": "random"}}))  # fmt: skip
    run = subprocess.run([*MIMIC, "sweep", "check", str(path)], capture_output=True, text=True)
    assert run.returncode == 2
    assert "space.lr" in run.stderr and "less than or equal to 1" in run.stderr
