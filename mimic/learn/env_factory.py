"""Making environments by Gymnasium id, and mapping normalised actions onto their box."""

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from mimic.errors import ConfigError
from mimic.learn.env_config import ENGINE_ENV_IDS, OPTIONS, EnvOptions, allowed

if TYPE_CHECKING:  # mimic.envs (MuJoCo, compiled kernels) is imported only for its ids
    from mimic.envs.amp_features import ExpertTransitions


def make_env(
    env_id: str, kwargs: EnvOptions | dict[str, Any] | None = None, **extra: Any
) -> gym.Env:
    """gym.make of an allowed id (mimic/learn/env_config.py), after registering MimicLab's
    envs; an env that refuses its options is a ConfigError of env.kwargs."""
    if not (allowed(env_id) or env_id in ENGINE_ENV_IDS):
        raise ConfigError("env.id", f"env id {env_id!r} is not allowed (mimic/learn/env_config.py)")
    if env_id.startswith("mimic/"):
        import mimic.envs  # noqa: F401  (registers the mimic/ namespace)
    options = kwargs.gym_kwargs() if isinstance(kwargs, EnvOptions) else dict(kwargs or {})
    try:
        return gym.make(env_id, **options, **extra)
    except (gym.error.Error, ValueError, TypeError) as e:
        raise ConfigError("env.kwargs", f"cannot make env {env_id!r}: {e}") from None


def expert_transitions(env_id: str, kwargs: EnvOptions | dict[str, Any]) -> "ExpertTransitions":
    """The expert AMP transitions an env offers from its clip (HumanoidAMPEnv and subclasses)."""
    import mimic.envs  # noqa: F401

    env_cls = gym.spec(env_id).entry_point
    if isinstance(env_cls, str):
        module, name = env_cls.split(":")
        env_cls = getattr(importlib.import_module(module), name)
    if not hasattr(env_cls, "expert_transitions"):
        raise ConfigError("env.id", f"env {env_id!r} has no clip to draw expert AMP features from")
    options = kwargs if isinstance(kwargs, EnvOptions) else OPTIONS[env_id].model_validate(kwargs)
    return env_cls.expert_transitions(options.motion, options.control_hz)


@dataclass(frozen=True)
class ActionScaling:
    """a_env = mid + half·a, with a ∈ [-1, 1] the policy's normalised action ("box"); an
    unbounded dimension, or scaling "none", passes a through (mid 0, half 1)."""

    mid: np.ndarray
    half: np.ndarray
    policy_low: np.ndarray  # the box in the policy's units (for the bound loss)
    policy_high: np.ndarray

    @classmethod
    def for_space(cls, space: gym.spaces.Box, scaling: str = "box") -> "ActionScaling":
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        bounded = np.isfinite(low) & np.isfinite(high)
        if scaling == "none":
            return cls(np.zeros_like(low), np.ones_like(low), low, high)
        mid = np.where(bounded, (low + high) / 2, 0.0)
        half = np.where(bounded, (high - low) / 2, 1.0)
        return cls(mid, half, np.where(bounded, -1.0, -np.inf), np.where(bounded, 1.0, np.inf))

    def to_env(self, a: np.ndarray) -> np.ndarray:
        # clip at the box: exploration noise may push a sample past it
        return self.mid + self.half * np.clip(a, self.policy_low, self.policy_high)


def deepmimic_action_units(env: gym.Env) -> np.ndarray | None:
    """Per action dimension, DeepMimic's normalised action per unit of the env's (its humanoid
    envs publish them: mimic/envs/action.py); None for an env without them."""
    units = getattr(env.unwrapped, "deepmimic_action_units", None)
    return None if units is None else np.asarray(units, dtype=np.float64)


def space_dims(env: gym.Env) -> tuple[int, int]:
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
        raise ValueError(f"expected a flat Box observation space, got {obs_space}")
    if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
        raise ValueError(f"expected a flat Box action space (continuous control), got {act_space}")
    return obs_space.shape[0], act_space.shape[0]
