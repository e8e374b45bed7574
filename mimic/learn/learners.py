"""Which learner a TrainConfig asks for, built with its own config and its demonstrations.

Every learner offers the `Learner` interface below. The learners never see the TrainConfig:
this factory hands AMP the expert transitions of the env's clip, and GAIL and BC their
demonstrations.
"""

from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
import torch
from torch import nn

from mimic.errors import ConfigError
from mimic.learn.config import AMPConfig, BCConfig, GAILConfig, PPOConfig, TrainConfig, TRPOConfig
from mimic.learn.networks import GaussianPolicy, ValueFunction


@runtime_checkable
class Learner(Protocol):
    """What the training loop (mimic/learn/train.py) asks of a learner."""

    needs_rollouts: ClassVar[bool]  # False: update(None, ...) learns from fixed data (BC)
    info_keys: ClassVar[list[str]]  # per-step env info the rollout keeps for it ("amp_obs")

    def update(self, batch, generator: torch.Generator) -> dict[str, float]:
        """One iteration's update from the batch (mimic.learn.rollout.Batch or None); metrics."""
        ...

    def networks(self) -> dict[str, nn.Module]:
        """The modules a checkpoint saves, by name ("policy", "value", "discriminator")."""
        ...

    def optimiser_states(self) -> dict: ...

    def load_optimiser_states(self, states: dict) -> None: ...

    def extra_state(self) -> dict:
        """Whatever else resuming exactly needs (replay buffers, generators), as tensors."""
        ...

    def load_extra_state(self, state: dict) -> None: ...


def demonstrations(cfg: TrainConfig) -> dict[str, np.ndarray]:
    """(obs, actions, next_obs) of the config's expert, in the policy's action units."""
    from mimic.learn.expert import load_expert_data

    env = cfg.env
    try:
        return load_expert_data(cfg.algo.expert, env.id, env.kwargs, env.action_scaling, cfg.seed)
    except ConfigError:
        raise
    except (ValueError, OSError) as e:
        raise ConfigError("algo.expert", str(e)) from None


def build_learner(cfg: TrainConfig, policy: GaussianPolicy, value: ValueFunction) -> Learner:
    algo = cfg.algo
    if isinstance(algo, AMPConfig):
        from mimic.learn.amp import AMP
        from mimic.learn.env_factory import expert_transitions

        return AMP(policy, value, algo, expert_transitions(cfg.env.id, cfg.env.kwargs), cfg.seed)
    if isinstance(algo, GAILConfig | BCConfig):
        data = demonstrations(cfg)
        try:
            if isinstance(algo, GAILConfig):
                from mimic.learn.gail import GAIL

                return GAIL(policy, value, algo, data)
            from mimic.learn.bc import BehaviourCloning

            return BehaviourCloning(policy, algo, data)
        except ValueError as e:  # demonstrations that do not fit the env
            raise ConfigError("algo.expert", str(e)) from None
    if isinstance(algo, PPOConfig):
        from mimic.learn.ppo import PPO

        return PPO(policy, value, algo)
    if isinstance(algo, TRPOConfig):
        from mimic.learn.trpo import TRPO

        return TRPO(policy, value, algo)
    raise TypeError(f"no learner for {type(algo).__name__}")
