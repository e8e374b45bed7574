"""Behaviour datasets (docs/offline/README.md §1): (s, a, s') transitions of training checkpoints.

Every checkpoint is first measured on its own (K episodes: mean/std DTW cost and length,
Fig. 6.3); checkpoints inside the iteration band and the DTW-cost band are kept, and their
episodes (the measuring ones included) are collected round-robin until the dataset holds the
target number of transitions. Whole episodes only, so each keeps its DTW cost and length for
the statistics table (Table 6.1) and histograms (Fig. 6.4). Actions are stored as the env got
them; the DTW cost is the env's (mimic.eval), which adds one per step missing to the horizon.
"""

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mimic.learn.env_factory import ActionScaling, make_env
from mimic.offline.config import DatasetConfig
from mimic.offline.episodes import Episode, OfflineDataset
from mimic.offline.minari_io import read_minari
from mimic.runs.rundir import RunDir


def load_dataset(path: str | Path) -> OfflineDataset:
    """A behaviour dataset from its file (.pt) or from a Minari dataset directory."""
    return read_minari(path) if Path(path).is_dir() else OfflineDataset.load(path)


# -- behaviour policies ------------------------------------------------------------------


def behaviour_checkpoints(source: str | list[str]) -> list[Path]:
    """The checkpoint files of a train run directory or of a checkpoint / policy file, or of
    each item of a list of those (a run's in step order)."""
    if isinstance(source, list):
        return [p for item in source for p in behaviour_checkpoints(item)]
    path = Path(source)
    if path.is_file():
        return [path]
    if path.is_dir():
        paths = [p for _, p in RunDir(path).checkpoint_files()]
        if not paths:
            raise ValueError(f"behaviour: {path} holds no checkpoints/ckpt_*.pt")
        return paths
    raise ValueError(f"behaviour: no such run directory or checkpoint file: {path}")


def training_iteration(path: Path) -> int:
    """The iteration a behaviour policy was trained to (a shipped policy file's from its
    sidecar), -1 where neither records one."""
    from mimic.learn.shipped import provenance

    return int(provenance(path).get("iterations", 0)) - 1


@torch.no_grad()
def run_episode(policy, env, scaling: ActionScaling, rng, stochastic: bool, seed: int) -> Episode:
    obs, _ = env.reset(seed=seed)
    std = policy.log_std.exp().numpy().astype(np.float64)
    obs_l, act_l, fall_l = [np.asarray(obs, np.float32)], [], []
    info: dict[str, Any] = {}
    terminated = done = False
    while not done:
        mean = policy.mean_action(torch.as_tensor(obs_l[-1])[None])[0].numpy().astype(np.float64)
        a = mean + std * rng.standard_normal(len(std)) if stochastic else mean
        a_env = scaling.to_env(a)
        obs, _, terminated, truncated, info = env.step(a_env)
        obs_l.append(np.asarray(obs, np.float32))
        act_l.append(a_env.astype(np.float32))
        fall_l.append(bool(info.get("fallen", False)))
        done = terminated or truncated
    return Episode(
        obs=np.stack(obs_l),
        actions=np.stack(act_l),
        terminated=bool(terminated),
        fallen=np.array(fall_l, dtype=bool),
        dtw_cost=float(info.get("dtw_cost", np.nan)),
        source=-1,
    )


def _stats(values) -> dict[str, float]:
    v = np.asarray(values, dtype=np.float64)
    return {"mean": float(v.mean()), "std": float(v.std())}


def episode_statistics(episodes: list[Episode], bins: int = 20) -> dict[str, Any]:
    """Table 6.1 (mean/std of DTW cost and length) and the Fig. 6.4 histograms."""
    cost = np.array([e.dtw_cost for e in episodes])
    length = np.array([e.length for e in episodes], dtype=np.float64)
    out: dict[str, Any] = {
        "episodes": len(episodes),
        "transitions": int(length.sum()),
        "dtw_cost": _stats(cost),
        "length": _stats(length),
    }
    for name, v in (("dtw_cost", cost), ("length", length)):
        counts, edges = np.histogram(v, bins=bins)
        out[f"{name}_histogram"] = {"counts": counts.tolist(), "edges": edges.tolist()}
    return out


def build_dataset(
    cfg: DatasetConfig,
    progress: Callable[[float, float, str], None] = lambda *_: None,
    should_stop: Callable[[], bool] = lambda: False,
    log: Callable[[int, dict[str, float]], None] = lambda *_: None,
) -> tuple[OfflineDataset, list[dict[str, Any]]]:
    """The dataset, and one record per checkpoint (kept or not) with its statistics."""
    from mimic.learn.policy import load_policy
    from mimic.runs.context import JobStopped

    paths = behaviour_checkpoints(cfg.behaviour)
    rng = np.random.default_rng(cfg.seed)
    env = scaling = None
    env_spec: dict[str, Any] | None = None
    records: list[dict[str, Any]] = []
    kept: list[tuple[int, Any, list[Episode]]] = []
    seed = cfg.seed * 1_000_003
    try:
        for n, path in enumerate(paths):
            iteration = training_iteration(path)
            if cfg.iterations and not cfg.iterations[0] <= iteration <= cfg.iterations[1]:
                continue
            train_cfg, policy, _ = load_policy(path)
            spec = train_cfg.env.model_dump(mode="json")  # {"id", "kwargs", "action_scaling"}
            # measured like an evaluation: training-only settings (horizon, pose_termination)
            # at the env's defaults, so a training shortcut does not shape the dataset
            kwargs = spec["kwargs"] = train_cfg.env.kwargs.for_evaluation().model_dump(mode="json")
            if cfg.horizon is not None:
                kwargs["horizon"] = cfg.horizon
            if env_spec is None:
                env_spec = spec
                env = make_env(spec["id"], kwargs)
                scaling = ActionScaling.for_space(env.action_space, spec["action_scaling"])
            elif spec != env_spec:
                raise ValueError(
                    f"behaviour: {path} ran {spec}, the first checkpoint {env_spec}; one "
                    "dataset holds one env"
                )
            episodes = []
            for _ in range(cfg.eval_episodes):
                episodes.append(run_episode(policy, env, scaling, rng, cfg.stochastic, seed))
                seed += 1
            stats = episode_statistics(episodes, cfg.histogram_bins)
            cost = stats["dtw_cost"]["mean"]
            inside = cfg.cost_band is None or cfg.cost_band[0] <= cost <= cfg.cost_band[1]
            record = {"checkpoint": str(path), "iteration": iteration, "kept": inside,
                      "dtw_cost": stats["dtw_cost"], "length": stats["length"]}  # fmt: skip
            records.append(record)
            log(len(records) - 1, {"checkpoint_iteration": iteration,
                                   "checkpoint_dtw_cost": cost,
                                   "checkpoint_length": stats["length"]["mean"]})  # fmt: skip
            if inside:
                kept.append((len(records) - 1, policy, episodes))
            progress(n + 1, len(paths), "checkpoints measured")
            if should_stop():
                raise JobStopped("stopped while measuring checkpoints")
        if cfg.cost_quantiles is not None and records:
            costs = [r["dtw_cost"]["mean"] for r in records]
            lo, hi = np.quantile(costs, cfg.cost_quantiles)
            for r in records:
                r["kept"] = r["kept"] and bool(lo <= r["dtw_cost"]["mean"] <= hi)
            kept = [k for k in kept if records[k[0]]["kept"]]
        if not kept:
            band = (
                f"cost_band {cfg.cost_band}"
                if cfg.cost_band
                else (
                    f"cost_quantiles {cfg.cost_quantiles}"
                    if cfg.cost_quantiles
                    else f"iterations {cfg.iterations}"
                )
            )
            measured = ", ".join(f"{r['iteration']}: {r['dtw_cost']['mean']:.1f}" for r in records)
            raise ValueError(
                f"no checkpoint inside {band}; measured mean DTW costs {measured or 'none'}"
            )
        sources = [records[i] for i, _, _ in kept]
        dataset = OfflineDataset(env_spec, [], sources)
        for s, (_, _, episodes) in enumerate(kept):
            for e in episodes:
                e.source = s
                dataset.episodes.append(e)
        turn = 0
        while dataset.num_transitions < cfg.transitions:
            s = turn % len(kept)
            e = run_episode(kept[s][1], env, scaling, rng, cfg.stochastic, seed)
            e.source, seed, turn = s, seed + 1, turn + 1
            dataset.episodes.append(e)
            progress(min(dataset.num_transitions, cfg.transitions), cfg.transitions, "transitions")
            if should_stop():
                raise JobStopped("stopped while collecting transitions")
    finally:
        if env is not None:
            env.close()
    return dataset, records


def evaluate_checkpoints(
    source: str | list[str], episodes: int, horizon: float | None, stochastic: bool, seed: int
) -> list[dict[str, Any]]:
    """Per checkpoint of a train run: mean/std DTW cost and length over `episodes` episodes
    (docs/offline/README.md §1) — the measuring half of build_dataset, without collecting more."""
    cfg = DatasetConfig(behaviour=source, transitions=1, eval_episodes=episodes,
                        horizon=horizon, stochastic=stochastic, seed=seed)  # fmt: skip
    return build_dataset(cfg)[1]
