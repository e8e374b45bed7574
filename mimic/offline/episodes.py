"""Behaviour episodes in memory and in their file (.pt, mimic.learn.checkpoint's format):
what mimic.offline.dataset builds and the Minari format (minari_io.py) carries."""

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mimic.learn.checkpoint import load_checkpoint, save_checkpoint

KIND = "dataset"


@dataclass
class Episode:
    obs: np.ndarray  # (T + 1, S): the reset's observation, then one per step
    actions: np.ndarray  # (T, A) in env units
    terminated: bool
    fallen: np.ndarray  # (T,) the simulator's fall flag of each step
    dtw_cost: float
    source: int  # index into OfflineDataset.sources

    @property
    def length(self) -> int:
        return len(self.actions)


@dataclass
class OfflineDataset:
    """Episodes of behaviour policies and the env they ran in."""

    env: dict[str, Any]  # {"id", "kwargs", "action_scaling"} of the behaviour runs
    episodes: list[Episode]
    sources: list[dict[str, Any]] = field(default_factory=list)  # per checkpoint: path, stats

    @property
    def num_transitions(self) -> int:
        return sum(e.length for e in self.episodes)

    def transitions(self, episodes: list[int] | None = None) -> dict[str, np.ndarray]:
        """Flat (s, a, s') arrays over the chosen episodes (all by default)."""
        chosen = [
            self.episodes[i]
            for i in (episodes if episodes is not None else range(len(self.episodes)))
        ]
        cat = np.concatenate
        return {
            "obs": cat([e.obs[:-1] for e in chosen]).astype(np.float32),
            "actions": cat([e.actions for e in chosen]).astype(np.float32),
            "next_obs": cat([e.obs[1:] for e in chosen]).astype(np.float32),
            "fallen": cat([e.fallen for e in chosen]).astype(bool),
            "terminated": cat(
                [np.r_[np.zeros(e.length - 1, bool), e.terminated] for e in chosen]
            ).astype(bool),
        }

    # -- files ---------------------------------------------------------------------------
    def save(self, path: Path, extra: dict[str, Any] | None = None) -> None:
        lengths = np.array([e.length for e in self.episodes], dtype=np.int64)
        payload = {
            "kind": KIND,
            "env": json.dumps(self.env),
            "sources": json.dumps(self.sources),
            "obs": np.concatenate([e.obs for e in self.episodes]).astype(np.float32),
            "actions": np.concatenate([e.actions for e in self.episodes]).astype(np.float32),
            "fallen": np.concatenate([e.fallen for e in self.episodes]).astype(bool),
            "lengths": lengths,
            "terminated": np.array([e.terminated for e in self.episodes], dtype=bool),
            "dtw_cost": np.array([e.dtw_cost for e in self.episodes], dtype=np.float64),
            "source": np.array([e.source for e in self.episodes], dtype=np.int64),
            **(extra or {}),
        }
        save_checkpoint(path, payload)

    @classmethod
    def load(cls, path: str | Path) -> "OfflineDataset":
        """From the file save() wrote (a Minari directory: mimic.offline.dataset.load_dataset)."""
        path = Path(path)
        if path.is_dir():
            raise ValueError(f"{path}: a directory, not a dataset file (.pt)")
        state = load_checkpoint(path)
        if state.get("kind") != KIND:
            raise ValueError(f"{path}: a {state.get('kind')!r} file, not a behaviour dataset")
        lengths = state["lengths"]
        obs_ends = np.cumsum(lengths + 1)
        act_ends = np.cumsum(lengths)
        episodes = []
        for i, n in enumerate(lengths):
            o0, a0 = obs_ends[i] - n - 1, act_ends[i] - n
            episodes.append(
                Episode(
                    obs=state["obs"][o0 : obs_ends[i]],
                    actions=state["actions"][a0 : act_ends[i]],
                    terminated=bool(state["terminated"][i]),
                    fallen=state["fallen"][a0 : act_ends[i]],
                    dtw_cost=float(state["dtw_cost"][i]),
                    source=int(state["source"][i]),
                )
            )
        return cls(json.loads(state["env"]), episodes, json.loads(state["sources"]))
