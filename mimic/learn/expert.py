"""Demonstrations for BC and GAIL/GAIfO: (obs, actions, next_obs) arrays, actions in the
learner's policy units. From a dataset file, a trained policy, or a linear controller."""

from pathlib import Path

import numpy as np
import torch

from mimic.learn.config import ExpertConfig
from mimic.learn.env_factory import ActionScaling, make_env


def load_expert_data(
    cfg: ExpertConfig, env_id: str, kwargs: dict, scaling: str, seed: int
) -> dict[str, np.ndarray]:
    if cfg.source == "dataset":
        return _load_dataset(Path(cfg.path))
    if cfg.source == "checkpoint":
        from mimic.learn.policy import load_policy

        expert_cfg, policy, _ = load_policy(cfg.path)
        if expert_cfg.env.id != env_id:
            raise ValueError(
                f"expert checkpoint {cfg.path} was trained on {expert_cfg.env.id!r}, "
                f"this run uses {env_id!r}"
            )

        @torch.no_grad()
        def act(obs: np.ndarray) -> np.ndarray:
            mean = policy.mean_action(torch.as_tensor(obs, dtype=torch.float32)[None])[0]
            return mean.numpy().astype(np.float64)
    else:
        gain = np.asarray(cfg.gain, dtype=np.float64)
        bias = np.zeros(gain.shape[0]) if cfg.bias is None else np.asarray(cfg.bias)

        def act(obs: np.ndarray) -> np.ndarray:
            return gain @ obs + bias

    return rollout_expert(act, env_id, kwargs, scaling, cfg.episodes, cfg.noise_std, seed)


def rollout_expert(act, env_id, kwargs, scaling, episodes, noise_std, seed) -> dict:
    env = make_env(env_id, kwargs)
    amap = ActionScaling.for_space(env.action_space, scaling)
    rng = np.random.default_rng([seed, 7])
    obs_l, act_l, next_l, returns = [], [], [], []
    try:
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + ep)
            done, total = False, 0.0
            while not done:
                a = act(np.asarray(obs, dtype=np.float64))
                if a.shape != env.action_space.shape:
                    raise ValueError(
                        f"expert gives actions of shape {a.shape}, env expects "
                        f"{env.action_space.shape}"
                    )
                a = a + noise_std * rng.standard_normal(a.shape)
                next_obs, r, term, trunc, _ = env.step(amap.to_env(a))
                obs_l.append(obs)
                act_l.append(a)
                next_l.append(next_obs)
                total += float(r)
                obs, done = next_obs, term or trunc
            returns.append(total)
    finally:
        env.close()
    return {
        "obs": np.asarray(obs_l, dtype=np.float32),
        "actions": np.asarray(act_l, dtype=np.float32),
        "next_obs": np.asarray(next_l, dtype=np.float32),
        "episode_returns": np.asarray(returns),
    }


def _load_dataset(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not a readable .npz dataset ({e})") from None
    for key in ("obs", "actions"):
        if key not in data:
            raise ValueError(f"{path}: missing array {key!r} (has {', '.join(data) or 'none'})")
    n = len(data["obs"])
    for key in ("actions", "next_obs"):
        if key in data and len(data[key]) != n:
            raise ValueError(f"{path}: {key!r} has {len(data[key])} rows, 'obs' has {n}")
    if data["obs"].ndim != 2 or data["actions"].ndim != 2:
        raise ValueError(f"{path}: 'obs' and 'actions' must be 2-D (rows × features)")
    return {k: v.astype(np.float32) for k, v in data.items()}
