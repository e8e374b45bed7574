"""Making environments by Gymnasium id, and mapping normalised actions onto their box."""

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np


def make_env(env_id: str, kwargs: dict[str, Any] | None = None, **extra: Any) -> gym.Env:
    """gym.make, after registering MimicLab's own envs when the id asks for them."""
    if env_id.startswith("mimic/"):
        import mimic.envs  # noqa: F401  (registers the mimic/ namespace)
    try:
        return gym.make(env_id, **(kwargs or {}), **extra)
    except gym.error.Error as e:
        raise ValueError(f"cannot make env {env_id!r}: {e}") from None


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


def space_dims(env: gym.Env) -> tuple[int, int]:
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
        raise ValueError(f"expected a flat Box observation space, got {obs_space}")
    if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
        raise ValueError(f"expected a flat Box action space (continuous control), got {act_space}")
    return obs_space.shape[0], act_space.shape[0]
