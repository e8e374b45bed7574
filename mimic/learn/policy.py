"""The policy, built, saved and loaded in one place.

A policy is DeepMimic's Gaussian MLP (mimic/learn/networks.py) with its observation
normaliser and the action box in the policy's units. `PolicySpec` holds everything that
builds one — layer sizes, activation, initial std, the normaliser's std floor and sample
limit, the action bounds — so the learner, every rollout worker, evaluation, an expert and a
shipped policy file build the same module; the weights and the normaliser's statistics and
settings travel in its state_dict (the normaliser keeps its floor and limit as buffers).

`load_policy` reads a training run directory (its latest checkpoint), a training checkpoint,
or a shipped policy file (written by mimic/learn/shipped.py): a dict of the format tag, the
spec, the training config as JSON and the policy's state_dict, loaded with
torch.load(weights_only=True) — no pickled code.
"""

import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mimic.errors import ConfigError
from mimic.learn.config import STORED_CONFIG, PolicyConfig, TrainConfig
from mimic.learn.env_factory import ActionScaling, deepmimic_action_units, make_env, space_dims
from mimic.learn.networks import GaussianPolicy
from mimic.learn.normaliser import RunningNormaliser


@dataclass(frozen=True)
class PolicySpec:
    """What builds a policy module (picklable: rollout workers get one)."""

    obs_dim: int
    act_dim: int
    hidden: tuple[int, ...]
    activation: str
    init_std: float | tuple[float, ...]  # one for all action dimensions, or one per dimension
    learn_std: bool
    init_output_scale: float | tuple[float, ...]
    obs_norm_std_floor: float
    obs_norm_samples: int
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]

    @classmethod
    def from_config(
        cls,
        p: PolicyConfig,
        obs_dim: int,
        act_dim: int,
        scaling: ActionScaling,
        deepmimic_units: np.ndarray | None = None,
    ) -> "PolicySpec":
        """`deepmimic_units`: the env's DeepMimic action units per dimension (DeepMimic's
        normalised action = policy action × units), for `std_units: deepmimic`."""
        std, out_scale = p.init_std, p.init_output_scale
        if p.std_units == "deepmimic":
            if deepmimic_units is None:
                raise ConfigError(
                    "policy.std_units", "'deepmimic' needs a humanoid env (this env has no "
                    "DeepMimic action units); use 'policy'"
                )  # fmt: skip
            std = tuple(float(x) for x in p.init_std / deepmimic_units)
            out_scale = tuple(float(x) for x in p.init_output_scale / deepmimic_units)
        return cls(
            obs_dim=obs_dim,
            act_dim=act_dim,
            hidden=tuple(p.hidden),
            activation=p.activation,
            init_std=std,
            learn_std=p.learn_std,
            init_output_scale=out_scale,
            obs_norm_std_floor=p.obs_norm_std_floor,
            obs_norm_samples=p.obs_norm_samples,
            action_low=tuple(float(x) for x in scaling.policy_low),
            action_high=tuple(float(x) for x in scaling.policy_high),
        )

    def build(self) -> GaussianPolicy:
        norm = RunningNormaliser(self.obs_dim, self.obs_norm_std_floor, self.obs_norm_samples)
        policy = GaussianPolicy(
            self.obs_dim,
            self.act_dim,
            list(self.hidden),
            self.activation,
            self.init_std,
            self.learn_std,
            self.init_output_scale,
            obs_norm=norm,
        )
        policy.set_action_bounds(np.asarray(self.action_low), np.asarray(self.action_high))
        return policy

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> "PolicySpec":
        fields = cls.__dataclass_fields__
        missing = sorted(set(fields) - set(doc))
        if missing:
            raise ValueError(f"policy spec lacks {', '.join(missing)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in doc.items()})


def probe_env(
    env_id: str, kwargs: dict, scaling: str = "box"
) -> tuple[int, int, ActionScaling, np.ndarray | None]:
    """(obs_dim, act_dim, action scaling, DeepMimic action units or None) of an env, made
    once and closed."""
    env = make_env(env_id, kwargs)
    try:
        scaled = ActionScaling.for_space(env.action_space, scaling)
        return (*space_dims(env), scaled, deepmimic_action_units(env))
    finally:
        env.close()


def spec_for_run(cfg: TrainConfig) -> tuple[PolicySpec, ActionScaling]:
    """The spec of a training config's policy on its env, and the env's action scaling."""
    obs_dim, act_dim, scaling, units = probe_env(cfg.env.id, cfg.env.kwargs, cfg.env.action_scaling)
    return PolicySpec.from_config(cfg.policy, obs_dim, act_dim, scaling, units), scaling


POLICY_FORMAT = "mimiclab-policy"
POLICY_VERSION = 1


def load_policy(source: str | os.PathLike) -> tuple[TrainConfig, GaussianPolicy, Path]:
    """(TrainConfig, policy with its trained weights in eval mode, file path) from a run
    directory, a training checkpoint or a shipped policy file."""
    from mimic.learn.checkpoint import CheckpointError

    cfg, spec, weights, path = read_policy(source)
    policy = spec.build()
    try:
        policy.load_state_dict(weights)
    except RuntimeError as e:  # e.g. written by an older build with other buffers
        raise CheckpointError(f"{path}: its policy does not fit this build: {e}") from None
    policy.eval()
    return cfg, policy, path


def read_policy(source: str | os.PathLike) -> tuple[TrainConfig, PolicySpec, dict, Path]:
    """(TrainConfig, PolicySpec, policy state_dict, file path) of a run directory, a training
    checkpoint or a shipped policy file, without building the module."""
    from mimic.learn.checkpoint import load_checkpoint

    path = resolve_source(source)
    shipped = _read_policy_file(path)
    if shipped is None:
        shipped = policy_of_checkpoint(load_checkpoint(path), path)
    return (*shipped, path)


def policy_of_checkpoint(state: dict[str, Any], path: Path):
    """(TrainConfig, PolicySpec, policy state_dict) of a loaded training checkpoint."""
    from mimic.learn.checkpoint import CheckpointError

    if state.get("kind") != "train" or "policy" not in state.get("networks", {}):
        raise CheckpointError(f"{path}: a checkpoint without a trained policy")
    cfg = TrainConfig.model_validate(state["config"], context=STORED_CONFIG)
    spec, _ = spec_for_run(cfg)
    return cfg, spec, state["networks"]["policy"]


def _read_policy_file(path: Path):
    """(TrainConfig, PolicySpec, state_dict) of a shipped policy file; None for any other."""
    import json

    import torch

    from mimic.learn.checkpoint import CheckpointError

    try:  # mmap: a training checkpoint is not read in full just to see its tag
        doc = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except Exception:  # not a torch zip file: load_checkpoint says what it is
        return None
    if not isinstance(doc, dict) or doc.get("format") != POLICY_FORMAT:
        return None
    if doc.get("version") != POLICY_VERSION:
        raise CheckpointError(
            f"{path}: policy file format version {doc.get('version')}, this build reads "
            f"{POLICY_VERSION}"
        )
    try:
        cfg = TrainConfig.model_validate(json.loads(doc["config"]), context=STORED_CONFIG)
        spec = PolicySpec.from_dict(doc["spec"])
        return cfg, spec, doc["state_dict"]
    except (KeyError, ValueError) as e:
        raise CheckpointError(f"{path}: a damaged policy file ({e})") from None


def resolve_source(source: str | os.PathLike) -> Path:
    """A run directory (its latest checkpoint) or a file."""
    from mimic.runs.rundir import RunDir

    path = Path(source)
    if path.is_dir():
        latest = RunDir(path).latest_checkpoint()
        if latest is None:
            raise FileNotFoundError(f"{path}: run directory has no checkpoint (checkpoints/latest)")
        return latest
    if not path.is_file():
        raise FileNotFoundError(f"{path}: neither a run directory nor a checkpoint file")
    return path
