"""The registry of job kinds: name -> config model + the dotted path of its run function.

A run function has the signature `run(config, ctx: JobContext) -> dict` (the result) and
lives in the engine; see mimic/jobs/runner.py for the context it gets.
"""

from dataclasses import dataclass
from importlib import import_module
from typing import Any

from pydantic import BaseModel, ValidationError

from mimic.jobs.play import PlayConfig
from mimic.jobs.render import RenderConfig
from mimic.jobs.synthetic import SyntheticConfig
from mimic.learn.config import EvaluateConfig, TrainConfig
from mimic.offline.config import BCStageConfig, DatasetConfig, DynamicsConfig, MiloConfig


@dataclass(frozen=True)
class JobKind:
    name: str
    description: str
    config_model: type[BaseModel]
    run_path: str  # "package.module:function", imported when the job runs

    def run_function(self):
        module, func = self.run_path.split(":")
        return getattr(import_module(module), func)


_KINDS = [
    JobKind(
        "render",
        "Kinematic playback of a motion clip to an MP4",
        RenderConfig,
        "mimic.jobs.render:run",
    ),
    JobKind(
        "play",
        "A trained or shipped policy acting deterministically, to an MP4 with the reference ghost",
        PlayConfig,
        "mimic.jobs.play:run",
    ),
    JobKind(
        "synthetic",
        "Service diagnostic: a deterministic SGD fit that logs, checkpoints and resumes",
        SyntheticConfig,
        "mimic.jobs.synthetic:run",
    ),
    JobKind(
        "train",
        "Train a policy: PPO (DeepMimic), TRPO/NPG, AMP, GAIL/GAIfO or behaviour cloning",
        TrainConfig,
        "mimic.jobs.learning:run_train",
    ),
    JobKind(
        "evaluate",
        "Evaluate a trained policy deterministically (return, length, DTW cost, pose error)",
        EvaluateConfig,
        "mimic.jobs.learning:run_evaluate",
    ),
    # offline imitation (mimic/offline): each stage names the previous one's output by job:ID
    JobKind(
        "dataset",
        "Behaviour dataset from training checkpoints (per-checkpoint DTW statistics, Minari)",
        DatasetConfig,
        "mimic.jobs.offline:run_dataset",
    ),
    JobKind(
        "dynamics",
        "Fit a dynamics ensemble (DenseNet MLPs predicting the state change) on a dataset",
        DynamicsConfig,
        "mimic.jobs.offline:run_dynamics",
    ),
    JobKind(
        "milo",
        "MILO: NPG/TRPO inside the learned model against an (s, s') discriminator + bonus",
        MiloConfig,
        "mimic.jobs.offline:run_milo_job",
    ),
    JobKind(
        "bc",
        "Behaviour cloning on a behaviour dataset, evaluated in the real env",
        BCStageConfig,
        "mimic.jobs.offline:run_bc_job",
    ),
]


def job_kinds() -> dict[str, JobKind]:
    return {k.name: k for k in _KINDS}


def get_kind(name: str) -> JobKind:
    kinds = job_kinds()
    if name not in kinds:
        raise KeyError(f"unknown job kind {name!r}; known kinds: {', '.join(kinds)}")
    return kinds[name]


def validate_config(kind: str, config: dict[str, Any]) -> BaseModel:
    """The validated config model; raises KeyError (kind) or pydantic.ValidationError."""
    return get_kind(kind).config_model.model_validate(config)


__all__ = ["JobKind", "ValidationError", "get_kind", "job_kinds", "validate_config"]
