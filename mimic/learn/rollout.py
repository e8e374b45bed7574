"""The sampler: N env slots in groups, samples written straight into shared arrays.

The slots are split into one group in the learner's process (num_workers 0) or one group per
worker process; every group samples the whole iteration at once with one batched policy
forward per step over its active slots (mimic/learn/env_slots.py), the processes in parallel.
Per iteration only the policy's weights go out and the episode-end figures come back; the
samples themselves are written into shared memory and gathered here into a Batch. For the
humanoid ids (with `batched_env`) a group steps its slots as the rows of one batched env on
`env_threads` MuJoCo threads (mimic/learn/vector_slots.py): the same samples, one env step
per time step for the whole group.

A slot steps `ceil(samples / N)` times per iteration; with `finish_episodes` it goes on until
its episode ends (at most `max_episode_steps_cap` more steps); a step where a slot stops
without its episode ending is marked as an episode end and bootstrapped like a truncation.
Where an env's exact state can be saved (mimic/learn/snapshot.py) episodes carry over
iterations and checkpoints; a resumed run steps the same episodes as one never stopped. A
slot's samples depend only on the seed, its index and the policy, so a run may be resumed
with another `num_workers`, `batched_env` or `env_threads`.
"""

import math
import multiprocessing as mp
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mimic.learn.acting import EPISODE_METRICS
from mimic.learn.config import RolloutConfig
from mimic.learn.env_factory import make_env
from mimic.learn.env_slots import (
    LocalGroup,
    ProcessGroup,
    SharedArrays,
    sample_layout,
)
from mimic.learn.networks import GaussianPolicy
from mimic.learn.policy import PolicySpec

__all__ = ["EPISODE_METRICS", "Batch", "Sampler"]


@dataclass
class Batch:
    """All slots' steps of one iteration, slot after slot, each in time order (the steps of
    episodes the env flagged invalid left out)."""

    obs: np.ndarray
    actions: np.ndarray
    stochastic: np.ndarray
    log_probs: np.ndarray  # log π(a|s) of the acting policy (at the mean if not stochastic)
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    episode_end: np.ndarray
    extras: dict[str, np.ndarray]
    reward_terms: dict[str, float]
    episode_returns: list[float]
    episode_lengths: list[int]
    episode_metrics: dict[str, float]
    invalid_episodes: int = 0  # flagged invalid by the env (info["valid"]): left out
    # (start bin, end bin, failed, length) of the finished episodes, where the envs draw
    # weighted starts (start_weights.py)
    episode_starts: list[tuple[int, int, bool, int]] = field(default_factory=list)
    # the groups' time in seconds, summed over them (CollectClock): env, forward, busy (their
    # collects' wall-clock) and worker_cpu (the CPU of the worker processes' groups)
    timing: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.rewards)

    def mean_episode_sum(self, values: np.ndarray) -> float:
        """Mean over the batch's episodes (cut ones included) of the sum of `values`."""
        ends = np.flatnonzero(self.episode_end) + 1
        sums = [chunk.sum() for chunk in np.split(values, ends) if len(chunk)]
        return float(np.mean(sums)) if sums else float("nan")


def env_threads(rollout: RolloutConfig, groups: int) -> int:
    """MuJoCo threads per group's batched env: as configured, or the CPUs shared out over
    the groups; at most the CPUs this process may run on."""
    cpus = len(os.sched_getaffinity(0))
    return min(rollout.env_threads or max(cpus // groups, 1), cpus)


def _info_dims(env_id: str, kwargs: dict, keys: list[str]) -> dict[str, int]:
    """The size of each info key the learner asks for, from one reset of a probe env."""
    if not keys:
        return {}
    env = make_env(env_id, kwargs)
    try:
        _, info = env.reset(seed=0)
        missing = [k for k in keys if k not in info]
        if missing:
            raise ValueError(f"env {env_id!r} reports no info {', '.join(missing)}")
        return {k: int(np.asarray(info[k]).size) for k in keys}
    finally:
        env.close()


class Sampler:
    """`rollout.num_envs` slots over `rollout.num_workers` processes (0: this process)."""

    def __init__(
        self,
        env_id: str,
        kwargs: dict,
        scaling: str,
        seed: int,
        rollout: RolloutConfig,
        spec: PolicySpec,
        info_keys: list[str] | None = None,
    ):
        n = self.num_envs = rollout.num_envs
        steps = math.ceil(rollout.samples_per_iter / n)
        cap = rollout.max_episode_steps_cap if rollout.finish_episodes else 0
        self.collect_args = (steps, rollout.finish_episodes, cap)
        self.info_keys = list(info_keys or [])
        dims = _info_dims(env_id, kwargs, self.info_keys)
        ctx = mp.get_context("spawn")
        layout = sample_layout(n, steps + cap, spec.obs_dim, spec.act_dim, dims)
        self.shared = SharedArrays(layout, ctx)
        split = np.array_split(np.arange(n), max(rollout.num_workers, 1))
        self.bounds = [(int(g[0]), int(g[-1]) + 1) for g in split]
        threads = env_threads(rollout, len(self.bounds)) if rollout.batched_env else None
        self.groups: list[LocalGroup | ProcessGroup] = []
        try:
            for lo, hi in self.bounds:
                args = (env_id, kwargs, scaling, seed, lo, hi)
                if rollout.num_workers == 0:
                    group = LocalGroup(*args, self.shared.arrays, self.info_keys, threads=threads)
                else:
                    group_args = (*args, self.info_keys, threads)
                    group = ProcessGroup(ctx, spec, group_args, self.shared)
                self.groups.append(group)
            for group in self.groups:
                if isinstance(group, ProcessGroup):
                    group.ready()
        except BaseException:
            self.close()
            raise

    def collect(self, policy: GaussianPolicy, iteration: int, rate: float) -> Batch:
        """One iteration's samples with `policy` (on the CPU), stochastic with prob. `rate`."""
        for group in self.groups:  # the worker processes run at the same time
            group.start_collect(policy, (iteration, rate, *self.collect_args))
        summaries = [group.finish_collect() for group in self.groups]
        times = [summary.pop("timing") for summary in summaries]
        batch = self._batch([s for summary in summaries for s in _per_slot(summary)])
        batch.timing = {
            "env": sum(t["env"] for t in times),
            "forward": sum(t["forward"] for t in times),
            "busy": sum(t["wall"] for t in times),
            "worker_cpu": sum(
                t["cpu"]
                for t, group in zip(times, self.groups, strict=True)
                if isinstance(group, ProcessGroup)
            ),
        }
        return batch

    def _batch(self, slots: list[dict[str, Any]]) -> Batch:
        a = self.shared.arrays
        lengths, dropped = a["length"], a["dropped"]
        kept = [~dropped[i, : lengths[i]] for i in range(self.num_envs)]

        def rows(arr: np.ndarray) -> np.ndarray:
            return np.concatenate([arr[i, : lengths[i]][kept[i]] for i in range(self.num_envs)])

        sums: dict[str, float] = {}
        counts: dict[str, int] = {}
        metrics: dict[str, list[float]] = {}
        for s in slots:
            for k, v in s["term_sums"].items():
                sums[k] = sums.get(k, 0.0) + v
                counts[k] = counts.get(k, 0) + s["term_counts"][k]
            for k, values in s["metrics"].items():
                metrics.setdefault(k, []).extend(values)
        return Batch(
            obs=rows(a["obs"]),
            actions=rows(a["actions"]),
            stochastic=rows(a["stochastic"]),
            log_probs=rows(a["log_probs"]),
            rewards=rows(a["rewards"]),
            next_obs=rows(a["next_obs"]),
            terminated=rows(a["terminated"]),
            episode_end=rows(a["episode_end"]),
            extras={k: rows(a[f"extra/{k}"]) for k in self.info_keys},
            reward_terms={k.removeprefix("reward_"): sums[k] / counts[k] for k in sorted(sums)},
            episode_returns=[r for s in slots for r in s["returns"]],
            episode_lengths=[n for s in slots for n in s["lengths"]],
            episode_metrics={k: float(np.mean(v)) for k, v in sorted(metrics.items()) if v},
            invalid_episodes=sum(s["invalid"] for s in slots),
            episode_starts=[b for s in slots for b in s["starts"]],
        )

    def set_start_weights(self, weights) -> None:
        """Every slot's later random starts by these clip-bin weights (start_weights.py)."""
        for group in self.groups:
            group.call("set_start_weights", [float(w) for w in weights])

    def states(self) -> list[dict[str, Any]]:
        """Per slot what its next iteration depends on (env state, observation, running
        episode, exploration generator), for a checkpoint."""
        return [s for group in self.groups for s in group.call("states")]

    def restore(self, states: list[dict[str, Any]]) -> None:
        if len(states) != self.num_envs:
            raise ValueError(f"checkpoint holds {len(states)} env states, run has {self.num_envs}")
        for group, (lo, hi) in zip(self.groups, self.bounds, strict=True):
            group.call("restore", states[lo:hi])

    def close(self) -> None:
        for group in self.groups:
            group.close()
        self.groups = []

    def __enter__(self) -> "Sampler":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _per_slot(summary: dict[str, list]) -> list[dict[str, Any]]:
    """A group's summary (lists over its slots) as one dict per slot."""
    per_slot = zip(*summary.values(), strict=True)
    return [dict(zip(summary, values, strict=True)) for values in per_slot]
