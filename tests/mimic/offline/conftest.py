"""Small real inputs for the offline stages: behaviour checkpoints of tiny policies on the
imitate env (walk, 1 s episodes), a dataset collected from them, an ensemble fitted on it."""

import pytest
import torch

from mimic.learn.checkpoint import save_checkpoint
from mimic.learn.config import TrainConfig
from mimic.learn.policy import spec_for_run
from mimic.offline.config import DatasetConfig, DynamicsConfig
from mimic.runs.context import JobContext
from mimic.runs.rundir import RunDir

ENV = {"id": "mimic/HumanoidImitate-v0",
       "kwargs": {"motion": "walk", "horizon": 1.0, "pose_termination": 0.5},
       "action_scaling": "none"}  # fmt: skip


def train_config() -> TrainConfig:
    return TrainConfig.model_validate(
        {"env": ENV, "policy": {"hidden": [16], "value_hidden": [16], "init_std": 0.05}}
    )


def write_behaviour_run(path, scales=(0.0, 0.3, 1.0)) -> RunDir:
    """A train run directory whose checkpoints are policies of growing output scale."""
    cfg = train_config()
    spec, _ = spec_for_run(cfg)
    run = RunDir(path)
    run.write_job("train", cfg.model_dump(mode="json"))
    for i, scale in enumerate(scales):
        torch.manual_seed(i)
        policy = spec.build()
        with torch.no_grad():
            policy.mean_net[-1].weight.mul_(scale * 100)
        ckpt = run.checkpoint_path(10 * (i + 1))
        save_checkpoint(ckpt, {"kind": "train", "config": cfg.model_dump(mode="json"),
                               "iteration": 10 * (i + 1),
                               "networks": {"policy": policy.state_dict()}})  # fmt: skip
        run.mark_latest(ckpt)
    return run


@pytest.fixture(scope="session")
def behaviour_run(tmp_path_factory) -> RunDir:
    return write_behaviour_run(tmp_path_factory.mktemp("behaviour"))


@pytest.fixture(scope="session")
def dataset_run(tmp_path_factory, behaviour_run) -> RunDir:
    from mimic.jobs.offline import run_dataset

    run = RunDir(tmp_path_factory.mktemp("dataset"))
    cfg = DatasetConfig(
        behaviour=str(behaviour_run.path), transitions=400, eval_episodes=3, horizon=1.0
    )
    run.write_result(run_dataset(cfg, JobContext(run)))
    return run


@pytest.fixture(scope="session")
def ensemble_run(tmp_path_factory, dataset_run) -> RunDir:
    from mimic.jobs.offline import run_dynamics

    run = RunDir(tmp_path_factory.mktemp("dynamics"))
    cfg = DynamicsConfig(dataset=str(dataset_run.latest_checkpoint()), hidden=[64, 64],
                         ensemble_size=3, epochs=15, lr=1e-3, replay_trajectories=3,
                         replay_steps=10, checkpoint_every=5)  # fmt: skip
    run.write_result(run_dynamics(cfg, JobContext(run)))
    return run
