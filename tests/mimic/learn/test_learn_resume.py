"""A run stopped and resumed writes the same metrics as one that was never stopped."""

import os
import signal
import subprocess
import sys
import time

import pytest

from mimic.learn.config import TrainConfig
from mimic.learn.train import TrainingStopped, reproducible, train
from mimic.runs.rundir import RunDir


def _tiny(env_id: str, workers: int, algo: dict | None = None) -> dict:
    return {
        "env": {"id": env_id},
        "algo": algo
        or {"name": "ppo", "gamma": 0.99, "epochs": 2, "minibatch_size": 64, "actor_lr": 3e-4},
        "policy": {"hidden": [16], "value_hidden": [16], "init_std": 0.5, "learn_std": True},
        "rollout": {"samples_per_iter": 300, "num_envs": 3, "num_workers": workers},
        "iterations": 6,
        "checkpoint_every": 4,
        "eval_episodes": 1,
    }


def _rows(path) -> list[dict]:
    return [reproducible(r) for r in RunDir(path).read_metrics()]


def _stop_after(n: int):
    calls = [0]

    def should_stop() -> bool:
        calls[0] += 1
        return calls[0] == n

    return should_stop


@pytest.mark.parametrize(
    "env_id,workers,algo",
    [
        ("Hopper-v5", 0, None),  # episodes carry over the stop: env state in the checkpoint
        ("InvertedPendulum-v5", 2, None),  # two worker processes
        ("InvertedPendulum-v5", 0, {"name": "trpo", "critic_epochs": 2}),
    ],
)
def test_stopped_and_resumed_equals_uninterrupted(tmp_path, env_id, workers, algo):
    cfg = TrainConfig.model_validate(_tiny(env_id, workers, algo))
    whole = train(cfg, RunDir(tmp_path / "whole"))
    with pytest.raises(TrainingStopped):
        train(cfg, RunDir(tmp_path / "split"), should_stop=_stop_after(2))  # not a scheduled one
    assert len(RunDir(tmp_path / "split").read_metrics()) == 2
    resumed = train(cfg, RunDir(tmp_path / "split"))
    assert _rows(tmp_path / "whole") == _rows(tmp_path / "split")
    assert [r["step"] for r in _rows(tmp_path / "split")] == list(range(6))
    assert whole["eval"] == resumed["eval"]


@pytest.mark.parametrize("name", ["smoke_deepmimic.yaml", "smoke_amp.yaml"])
def test_resume_of_a_humanoid_run(tmp_path, config_doc, name):
    doc = config_doc(name)  # AMP: replay buffers and the expert sampler's RNG resume too
    doc.update(iterations=3, checkpoint_every=5, eval_episodes=0)
    cfg = TrainConfig.model_validate(doc)
    train(cfg, RunDir(tmp_path / "whole"))
    with pytest.raises(TrainingStopped):
        train(cfg, RunDir(tmp_path / "split"), should_stop=_stop_after(1))
    train(cfg, RunDir(tmp_path / "split"))
    assert _rows(tmp_path / "whole") == _rows(tmp_path / "split")


def test_sigterm_to_mimic_job_run_checkpoints_and_resumes(tmp_path):
    doc = _tiny("Hopper-v5", 0)
    doc.update(iterations=12, eval_episodes=0)
    doc["rollout"]["samples_per_iter"] = 1500
    cfg = TrainConfig.model_validate(doc)
    for name in ("whole", "split"):
        RunDir(tmp_path / name).write_job("train", cfg.model_dump(mode="json"))
    cmd = [sys.executable, "-m", "mimic.cli", "job", "run"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    assert subprocess.run([*cmd, str(tmp_path / "whole")], env=env).returncode == 0
    proc = subprocess.Popen([*cmd, str(tmp_path / "split")], env=env)
    split = RunDir(tmp_path / "split")
    deadline = time.monotonic() + 120
    while len(split.read_metrics()) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 3  # stopped after writing a checkpoint
    stopped_at = len(split.read_metrics())
    assert 2 <= stopped_at < 12
    assert split.latest_checkpoint().name == f"ckpt_{stopped_at - 1:08d}.pt"
    assert split.read_result() is None
    assert subprocess.run([*cmd, str(split.path)], env=env).returncode == 0
    assert _rows(tmp_path / "whole") == _rows(split.path)
    assert split.read_result()["iterations"] == 12
