"""Behaviour datasets in the Farama Minari format (HDF5 storage), so other offline-RL tools
read them: one Minari episode per behaviour episode, observations T + 1 and actions T, the
simulator's fall flag as a per-step info, and per episode its DTW cost and source checkpoint
in the episode metadata. The env (id, kwargs, action scaling) and the checkpoint table go
into the dataset metadata as JSON strings (Minari's metadata is flat)."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np

from mimic.offline.episodes import Episode, OfflineDataset


def _spaces(dataset: OfflineDataset) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    e = dataset.episodes[0]
    s, a = e.obs.shape[1], e.actions.shape[1]
    return (
        gym.spaces.Box(-np.inf, np.inf, (s,), np.float32),
        gym.spaces.Box(-np.inf, np.inf, (a,), np.float32),
    )


def write_minari(dataset: OfflineDataset, path: str | Path, dataset_id: str) -> Path:
    """A new Minari dataset directory at `path` (refused if one is there)."""
    import minari
    from minari.data_collector import EpisodeBuffer
    from minari.dataset.minari_storage import MinariStorage

    if not dataset.episodes:
        raise ValueError("cannot write an empty dataset")
    path = Path(path)
    obs_space, act_space = _spaces(dataset)
    storage = MinariStorage.new(path, observation_space=obs_space, action_space=act_space,
                                data_format="hdf5")  # fmt: skip
    storage.update_metadata(
        {
            "dataset_id": dataset_id,
            "minari_version": minari.__version__,
            "algorithm_name": "mimiclab behaviour checkpoints",
            "mimiclab_env": json.dumps(dataset.env),
            "mimiclab_sources": json.dumps(dataset.sources),
        }
    )
    buffers = []
    for i, e in enumerate(dataset.episodes):
        buffers.append(
            EpisodeBuffer(
                id=i,
                observations=e.obs.astype(np.float32),
                actions=e.actions.astype(np.float32),
                rewards=np.zeros(e.length).tolist(),
                terminations=[False] * (e.length - 1) + [e.terminated],
                truncations=[False] * (e.length - 1) + [not e.terminated],
                infos={"fallen": e.fallen.astype(bool)},
            )
        )
    storage.update_episodes(buffers)
    storage.update_episode_metadata(
        [{"dtw_cost": e.dtw_cost, "source": e.source} for e in dataset.episodes]
    )
    return path


def read_minari(path: str | Path) -> OfflineDataset:
    """A dataset written by write_minari (or any Minari dataset with Box spaces; its env and
    DTW costs are then unknown: env {} and NaN costs)."""
    from minari import MinariDataset

    path = Path(path)
    if not (path / "metadata.json").is_file():
        raise ValueError(f"{path}: not a Minari dataset directory (no metadata.json)")
    data = MinariDataset(path)
    meta = data.storage.metadata
    extra = list(data.storage.get_episode_metadata(range(data.total_episodes)))
    episodes = []
    for ep, em in zip(data.iterate_episodes(), extra, strict=True):
        n = len(ep.actions)
        fallen = ep.infos.get("fallen", np.zeros(n, bool))
        episodes.append(
            Episode(
                obs=np.asarray(ep.observations, dtype=np.float32),
                actions=np.asarray(ep.actions, dtype=np.float32),
                terminated=bool(ep.terminations[-1]),
                fallen=np.asarray(fallen, dtype=bool)[:n],
                dtw_cost=float(em.get("dtw_cost", np.nan)),
                source=int(em.get("source", -1)),
            )
        )
    env = json.loads(meta.get("mimiclab_env", "{}"))
    sources = json.loads(meta.get("mimiclab_sources", "[]"))
    return OfflineDataset(env, episodes, sources)
