"""The service's diagnostic kind resumes exactly: stopped and resumed equals uninterrupted."""

import json

import torch

from mimic.jobs.runner import JobContext, JobStopped
from mimic.jobs.synthetic import SyntheticConfig, run
from mimic.runs.rundir import RunDir

CONFIG = SyntheticConfig(steps=30, work=3, checkpoint_every=7, rows=64, dim=4, batch=8)


class StopAt(JobContext):
    def __init__(self, run_dir, at):
        super().__init__(run_dir)
        self.at = at

    def should_stop(self) -> bool:
        rows = self.run_dir.read_metrics()
        return bool(rows) and rows[-1]["step"] >= self.at


def values(rd: RunDir) -> list[tuple]:
    return [(r["step"], r["loss"], r["grad_norm"]) for r in rd.read_metrics()]


def test_stop_and_resume_repeat_the_uninterrupted_run(tmp_path):
    whole = RunDir(tmp_path / "whole")
    result = run(CONFIG, JobContext(whole))
    split = RunDir(tmp_path / "split")
    try:
        run(CONFIG, StopAt(split, 10))
        raise AssertionError("expected a stop")
    except JobStopped:
        pass
    assert split.latest_checkpoint().name == "ckpt_00000010.pt"  # written on the way out
    assert torch.load(split.latest_checkpoint(), weights_only=True)["step"] == 10
    with split.metrics_file.open("a") as f:  # a row past the checkpoint, as after a kill
        f.write(json.dumps({"step": 11, "wall_time": 0.0, "loss": 9.0, "grad_norm": 9.0}) + "\n")
    assert run(CONFIG, JobContext(RunDir(split.path))) == result
    assert values(split) == values(whole)
    assert [r["step"] for r in split.read_metrics()] == list(range(1, 31))
