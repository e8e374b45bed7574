"""Each iteration's metrics say where its time went (time/*, mimic/learn/train.py), measured
inside the rollout processes as well as in the learner."""

import pytest

from mimic.learn.config import TrainConfig
from mimic.learn.train import reproducible, train
from mimic.runs.rundir import RunDir

PARTS = ("env", "forward", "sampler", "collect", "update", "other", "idle")


def _config(workers: int, batched: bool) -> dict:
    return {
        "env": {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk", "horizon": 1.0}},
        "policy": {"hidden": [32], "value_hidden": [32]},
        "rollout": {
            "samples_per_iter": 128,
            "num_envs": 4,
            "num_workers": workers,
            "batched_env": batched,
            "env_threads": 1,
        },
        "iterations": 2,
        "eval_episodes": 0,
    }


@pytest.mark.parametrize(("workers", "batched"), [(0, False), (0, True), (2, True)])
def test_every_iteration_says_where_its_time_went(tmp_path, workers, batched):
    train(TrainConfig.model_validate(_config(workers, batched)), RunDir(tmp_path))
    rows = RunDir(tmp_path).read_metrics()
    groups = max(workers, 1)
    for row in rows:
        times = {p: row[f"time/{p}_us"] for p in PARTS}
        assert all(v >= 0 for v in times.values()), times
        # the env and the policy did work in every group, whichever process it ran in
        assert times["env"] > 0 and times["forward"] > 0, times
        # the groups' own time fits in their collect, each group in its share of it
        assert times["env"] + times["forward"] + times["sampler"] <= groups * times["collect"]
        assert times["update"] > 0
        # a resumed run is compared without them (test_learn_resume.py)
        kept = reproducible(row)
        assert "samples" in kept and "episode_return" in kept
        assert not [k for k in kept if k.startswith("time/") or k.endswith("_s")]
