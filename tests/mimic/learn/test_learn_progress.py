"""Progress is reported against the limit that ends the run; a sample budget ends it."""

import json

from mimic.learn.config import TrainConfig
from mimic.learn.train import train
from mimic.runs.rundir import RunDir


def _cfg(**limits) -> TrainConfig:
    return TrainConfig.model_validate(
        {
            "env": {"id": "InvertedPendulum-v5"},
            "policy": {"hidden": [8], "value_hidden": [8]},
            "rollout": {"samples_per_iter": 100, "num_envs": 2},
            "eval_episodes": 0,
            **limits,
        }
    )


def _progress(run_dir: RunDir) -> dict:
    return json.loads((run_dir.path / "progress.json").read_text())


def test_iterations_bind_by_default(tmp_path):
    run = RunDir(tmp_path)
    train(_cfg(iterations=3), run)
    assert _progress(run) == {"done": 3.0, "total": 3.0, "unit": "iterations"}


def test_a_sample_budget_binds_and_stops_the_run(tmp_path):
    run = RunDir(tmp_path)
    result = train(_cfg(iterations=1000, max_samples=250), run)
    assert result["stopped_by"] == "max_samples"
    assert result["iterations"] == 3 and result["samples"] == 300  # 100 per iteration
    assert _progress(run) == {"done": 300.0, "total": 250.0, "unit": "samples"}
    assert run.latest_checkpoint().name == "ckpt_00000002.pt"
    again = train(_cfg(iterations=1000, max_samples=250), run)  # resumed: nothing more to do
    assert again["iterations"] == 3 and len(run.read_metrics()) == 3


def test_a_wall_clock_budget_is_reported_in_seconds(tmp_path):
    run = RunDir(tmp_path)
    result = train(_cfg(iterations=10**6, max_wall_time_s=1.0), run)
    progress = _progress(run)
    assert result["stopped_by"] == "max_wall_time_s"
    assert progress["unit"] == "s" and progress["total"] == 1.0
    assert progress["done"] >= 1.0
