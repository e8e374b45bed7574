"""Vectorised rollouts: env slots stepped in this process or spread over worker processes.

Every env slot has its own numpy generator for exploration noise, seeded from
(seed, slot), and its own env seeded the same way on its first reset. Where an env's exact
state can be saved (mimic/learn/snapshot.py) envs persist across iterations, episodes
carry over, and the state is part of a checkpoint. Where it cannot (MimicLab's humanoid
envs), every iteration starts fresh episodes seeded from (seed, slot, iteration), as
DeepMimic's workers do; use finish_episodes so that episodes are not cut short. Either way
a resumed run steps the same episodes as one never stopped.

A worker process holds a group of slots and a copy of the policy, and runs one whole
iteration per request (DeepMimic's MPI workers do the same); only the policy's weights go
out and the samples come back, once per iteration.
"""

import json
import multiprocessing as mp
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from mimic.learn.env_factory import ActionScaling, make_env
from mimic.learn.networks import GaussianPolicy
from mimic.learn.policy import PolicySpec
from mimic.learn.snapshot import SnapshotUnsupported, get_env_state, set_env_state

# episode-level info keys an env reports at episode end (MimicLab's imitation envs, spec §12)
EPISODE_METRICS = ("dtw_cost", "pose_error")


@dataclass
class Segment:
    """The steps one env slot took in one iteration, in time order."""

    obs: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    stochastic: list[bool] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    next_obs: list[np.ndarray] = field(default_factory=list)
    terminated: list[bool] = field(default_factory=list)
    episode_end: list[bool] = field(default_factory=list)
    extras: dict[str, list[np.ndarray]] = field(default_factory=dict)
    reward_terms: dict[str, list[float]] = field(default_factory=dict)
    episode_returns: list[float] = field(default_factory=list)
    episode_lengths: list[int] = field(default_factory=list)
    episode_metrics: dict[str, list[float]] = field(default_factory=dict)


@dataclass
class Batch:
    """All slots' segments concatenated (slot order), as flat arrays."""

    obs: np.ndarray
    actions: np.ndarray
    stochastic: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    episode_end: np.ndarray
    extras: dict[str, np.ndarray]
    reward_terms: dict[str, float]
    episode_returns: list[float]
    episode_lengths: list[int]
    episode_metrics: dict[str, float]

    def __len__(self) -> int:
        return len(self.rewards)

    def mean_episode_sum(self, values: np.ndarray) -> float:
        """Mean over the batch's episodes (cut ones included) of the sum of `values`."""
        ends = np.flatnonzero(self.episode_end) + 1
        sums = [chunk.sum() for chunk in np.split(values, ends) if len(chunk)]
        return float(np.mean(sums)) if sums else float("nan")

    @classmethod
    def concat(cls, segments: list[Segment]) -> "Batch":
        def cat(getter, dtype):
            return np.asarray([x for s in segments for x in getter(s)], dtype=dtype)

        extra_keys = segments[0].extras.keys()

        def means(getter) -> dict[str, float]:
            keys = sorted({k for s in segments for k in getter(s)})
            values = {k: [v for s in segments for v in getter(s).get(k, [])] for k in keys}
            return {k: float(np.mean(v)) for k, v in values.items() if v}

        return cls(
            obs=cat(lambda s: s.obs, np.float32),
            actions=cat(lambda s: s.actions, np.float32),
            stochastic=cat(lambda s: s.stochastic, bool),
            rewards=cat(lambda s: s.rewards, np.float64),
            next_obs=cat(lambda s: s.next_obs, np.float32),
            terminated=cat(lambda s: s.terminated, bool),
            episode_end=cat(lambda s: s.episode_end, bool),
            extras={k: cat(lambda s, k=k: s.extras[k], np.float32) for k in extra_keys},
            reward_terms=means(lambda s: s.reward_terms),
            episode_returns=[r for s in segments for r in s.episode_returns],
            episode_lengths=[n for s in segments for n in s.episode_lengths],
            episode_metrics=means(lambda s: s.episode_metrics),
        )


class _Slot:
    def __init__(self, env_id: str, kwargs: dict, scaling: str, seed: int, index: int):
        self.env = make_env(env_id, kwargs)
        self.action_map = ActionScaling.for_space(self.env.action_space, scaling)
        self.seed, self.index = seed, index
        self.rng = np.random.default_rng([seed, index])
        self.reset([seed, index])
        try:
            get_env_state(self.env)
            self.persistent = True
        except SnapshotUnsupported:
            self.persistent = False

    def reset(self, entropy: list[int]) -> None:
        env_seed = int(np.random.SeedSequence(entropy).generate_state(1)[0])
        obs, _ = self.env.reset(seed=env_seed)
        self.obs = np.asarray(obs, dtype=np.float32)
        self.ep_return = 0.0
        self.ep_length = 0

    def begin_iteration(self, iteration: int) -> None:
        if not self.persistent:
            self.reset([self.seed, self.index, iteration])

    def state(self) -> dict[str, Any]:
        return {
            "env": get_env_state(self.env) if self.persistent else {},
            "rng": json.dumps(self.rng.bit_generator.state),
            "obs": self.obs,
            "ep_return": self.ep_return,
            "ep_length": self.ep_length,
        }

    def restore(self, state: dict[str, Any]) -> None:
        if self.persistent:
            set_env_state(self.env, state["env"])
        self.rng.bit_generator.state = json.loads(state["rng"])
        self.obs = np.asarray(state["obs"], dtype=np.float32)
        self.ep_return = float(state["ep_return"])
        self.ep_length = int(state["ep_length"])


class EnvGroup:
    """A group of env slots stepped in lockstep with one batched policy forward per step."""

    def __init__(
        self,
        env_id: str,
        kwargs: dict,
        scaling: str,
        seed: int,
        indices: list[int],
        info_keys: list[str],
    ):
        self.slots = [_Slot(env_id, kwargs, scaling, seed, i) for i in indices]
        self.info_keys = info_keys

    @torch.no_grad()
    def collect(
        self,
        policy: GaussianPolicy,
        iteration: int,
        steps_per_slot: int,
        rate: float,
        finish_episodes: bool,
        extra_cap: int,
    ) -> list[Segment]:
        for slot in self.slots:
            slot.begin_iteration(iteration)
        std = policy.log_std.exp().numpy().astype(np.float64)
        segments = [Segment(extras={k: [] for k in self.info_keys}) for _ in self.slots]
        active = list(range(len(self.slots)))
        steps = 0
        while active:
            obs = torch.as_tensor(np.stack([self.slots[i].obs for i in active]))
            means = policy.mean_action(obs).numpy().astype(np.float64)
            still = []
            for row, i in enumerate(active):
                slot, seg = self.slots[i], segments[i]
                noise = slot.rng.standard_normal(len(std))
                stochastic = bool(slot.rng.random() < rate)
                action = means[row] + std * noise if stochastic else means[row]
                next_obs, reward, terminated, truncated, info = slot.env.step(
                    slot.action_map.to_env(action)
                )
                next_obs = np.asarray(next_obs, dtype=np.float32)
                slot.ep_return += float(reward)
                slot.ep_length += 1
                ended = bool(terminated or truncated)
                seg.obs.append(slot.obs)
                seg.actions.append(action.astype(np.float32))
                seg.stochastic.append(stochastic)
                seg.rewards.append(float(reward))
                seg.next_obs.append(next_obs)
                seg.terminated.append(bool(terminated))
                seg.episode_end.append(ended)
                for k in self.info_keys:
                    seg.extras[k].append(np.asarray(info[k], dtype=np.float32))
                for k, v in info.items():
                    if k.startswith("reward_") and np.isscalar(v):
                        seg.reward_terms.setdefault(k.removeprefix("reward_"), []).append(v)
                if ended:
                    seg.episode_returns.append(slot.ep_return)
                    seg.episode_lengths.append(slot.ep_length)
                    for k in EPISODE_METRICS:
                        if k in info:
                            seg.episode_metrics.setdefault(k, []).append(float(info[k]))
                    slot.ep_return, slot.ep_length = 0.0, 0
                    next_obs, _ = slot.env.reset()
                    next_obs = np.asarray(next_obs, dtype=np.float32)
                slot.obs = next_obs
                done = steps + 1 >= steps_per_slot and (
                    not finish_episodes or ended or steps + 1 >= steps_per_slot + extra_cap
                )
                if not done:
                    still.append(i)
                elif not ended:
                    seg.episode_end[-1] = True  # cut here: bootstrapped like a truncation
            active = still
            steps += 1
        return segments

    def states(self) -> list[dict[str, Any]]:
        return [s.state() for s in self.slots]

    def restore(self, states: list[dict[str, Any]]) -> None:
        for slot, state in zip(self.slots, states, strict=True):
            slot.restore(state)


def _worker_main(conn, env_id, kwargs, scaling, seed, indices, info_keys, spec) -> None:
    torch.set_num_threads(1)
    group = EnvGroup(env_id, kwargs, scaling, seed, indices, info_keys)
    policy = spec.build()
    while True:
        cmd, payload = conn.recv()
        try:
            if cmd == "collect":
                weights, args = payload
                policy.load_state_dict(weights)
                conn.send(("ok", group.collect(policy, *args)))
            elif cmd == "states":
                conn.send(("ok", group.states()))
            elif cmd == "restore":
                group.restore(payload)
                conn.send(("ok", None))
            elif cmd == "close":
                conn.send(("ok", None))
                return
        except Exception as e:  # reported to the learner, which raises it
            conn.send(("error", f"{type(e).__name__}: {e}"))


class RolloutWorkers:
    """`num_envs` slots over `num_workers` processes (0: all in this process)."""

    def __init__(
        self,
        env_id: str,
        kwargs: dict,
        scaling: str,
        seed: int,
        num_envs: int,
        num_workers: int,
        spec: PolicySpec,
        info_keys: list[str] | None = None,
    ):
        self.num_envs = num_envs
        info_keys = info_keys or []
        groups = np.array_split(np.arange(num_envs), max(num_workers, 1))
        self.local: EnvGroup | None = None
        self.conns = []
        self.procs = []
        if num_workers == 0:
            self.local = EnvGroup(env_id, kwargs, scaling, seed, list(range(num_envs)), info_keys)
            return
        ctx = mp.get_context("spawn")  # no forked torch/MuJoCo state in the children
        for idx in groups:
            parent, child = ctx.Pipe()
            proc = ctx.Process(
                target=_worker_main,
                args=(child, env_id, kwargs, scaling, seed, idx.tolist(), info_keys, spec),
                daemon=True,
            )
            proc.start()
            self.conns.append(parent)
            self.procs.append(proc)

    def _ask(self, messages: list[tuple[str, Any]]) -> list[Any]:
        for conn, msg in zip(self.conns, messages, strict=True):
            conn.send(msg)
        replies = []
        for conn, proc in zip(self.conns, self.procs, strict=True):
            try:
                status, value = conn.recv()
            except (EOFError, OSError):
                raise RuntimeError(
                    f"rollout worker {proc.pid} exited (exit code {proc.exitcode})"
                ) from None
            if status != "ok":
                raise RuntimeError(f"rollout worker failed: {value}")
            replies.append(value)
        return replies

    def collect(
        self,
        policy: GaussianPolicy,
        iteration: int,
        samples: int,
        rate: float,
        finish_episodes: bool = False,
        extra_cap: int = 2000,
    ) -> Batch:
        steps_per_slot = -(-samples // self.num_envs)  # ceil
        args = (iteration, steps_per_slot, rate, finish_episodes, extra_cap)
        if self.local is not None:
            return Batch.concat(self.local.collect(policy, *args))
        weights = {k: v.detach().cpu() for k, v in policy.state_dict().items()}
        replies = self._ask([("collect", (weights, args))] * len(self.conns))
        return Batch.concat([seg for segs in replies for seg in segs])

    def states(self) -> list[dict[str, Any]]:
        if self.local is not None:
            return self.local.states()
        return [s for states in self._ask([("states", None)] * len(self.conns)) for s in states]

    def restore(self, states: list[dict[str, Any]]) -> None:
        if len(states) != self.num_envs:
            raise ValueError(f"checkpoint holds {len(states)} env states, run has {self.num_envs}")
        if self.local is not None:
            self.local.restore(states)
            return
        sizes = [len(g) for g in np.array_split(np.arange(self.num_envs), len(self.conns))]
        parts, start = [], 0
        for n in sizes:
            parts.append(("restore", states[start : start + n]))
            start += n
        self._ask(parts)

    def close(self) -> None:
        for conn in self.conns:
            try:
                conn.send(("close", None))
                conn.recv()
            except (OSError, EOFError):
                pass
        for proc in self.procs:
            proc.join(timeout=5)
        self.conns, self.procs = [], []

    def __enter__(self) -> "RolloutWorkers":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

