"""What every slot group does alike, one env per slot or a batched env's rows: acting with
the policy (mean plus each slot's own exploration noise, forwards of FORWARD_ROWS rows so a
row's result does not depend on which slots share it), the slots' seeds and the per-slot
summary of an iteration (mimic/learn/env_slots.py's module doc), and the clock that says
where a group's collect spent its time."""

import math
import time

import numpy as np
import torch

from mimic.learn.networks import GaussianPolicy

# episode-level info keys an env reports at episode end (MimicLab's imitation envs)
EPISODE_METRICS = ("dtw_cost", "pose_error")
# the shipped humanoid configs step 4 slots per rollout process: a 4-row forward of the 1024-512
# net costs 352 µs here, a 16-row one 613 (one thread); end to end 2,314 against 2,137 samples/s
# (bench/learn_throughput.py, 2026-12-19). Groups of many slots pay more forwards.
FORWARD_ROWS = 4


def batched_means(policy: GaussianPolicy, obs: np.ndarray) -> np.ndarray:
    """μ(s) of each row, in forwards of exactly FORWARD_ROWS rows (see the module doc)."""
    n = len(obs)
    x = np.zeros((-(-n // FORWARD_ROWS) * FORWARD_ROWS, obs.shape[1]), dtype=np.float32)
    x[:n] = obs
    chunks = [
        policy.mean_action(torch.from_numpy(x[k : k + FORWARD_ROWS]))
        for k in range(0, len(x), FORWARD_ROWS)
    ]
    return torch.cat(chunks)[:n].numpy().astype(np.float64)


def env_seed(entropy: list[int]) -> int:
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def new_summary(n: int) -> dict[str, list]:
    """A group's per-slot summary of an iteration: lists over its n slots."""
    return {
        "returns": [[] for _ in range(n)],
        "lengths": [[] for _ in range(n)],
        "metrics": [{} for _ in range(n)],
        "term_sums": [{} for _ in range(n)],
        "term_counts": [{} for _ in range(n)],
        "invalid": [0] * n,
    }


class CollectClock:
    """Where one group's collect spent its time: its wall-clock and its process's CPU time
    (MuJoCo's threads included), of which the env's steps and resets and the policy's
    forwards; the rest is the sampler's own bookkeeping."""

    def __init__(self):
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()
        self.env_s = self.forward_s = 0.0

    def env(self, fn, *args, **kwargs):
        """fn(*args, **kwargs), timed as the env's."""
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            self.env_s += time.perf_counter() - t0

    def times(self) -> dict[str, float]:
        return {
            "wall": time.perf_counter() - self.wall0,
            "cpu": time.process_time() - self.cpu0,
            "env": self.env_s,
            "forward": self.forward_s,
        }


class Exploration:
    """An iteration's acting: the policy's mean plus, with probability `rate`, Gaussian noise,
    each slot drawing from its own generator; its forwards are timed on `clock`."""

    def __init__(self, policy: GaussianPolicy, rate: float, clock: CollectClock):
        self.policy, self.rate, self.clock = policy, rate, clock
        self.std = policy.log_std.exp().numpy().astype(np.float64)
        dim = len(self.std)
        self.log_norm = -np.log(self.std).sum() - 0.5 * dim * math.log(2 * math.pi)

    def act(self, a: dict[str, np.ndarray], rows: np.ndarray, rngs: list, t: int) -> np.ndarray:
        """The actions (policy units) of the slots at `rows`, whose generators are `rngs`;
        writes their observations, actions, noise flags and log-probabilities at column t."""
        obs = a["obs_now"][rows]
        t0 = time.perf_counter()
        means = batched_means(self.policy, obs)
        self.clock.forward_s += time.perf_counter() - t0
        dim = len(self.std)
        noise = np.empty((len(rows), dim))
        stochastic = np.empty(len(rows), dtype=bool)
        for r, rng in enumerate(rngs):  # each slot's own draws, in a fixed order
            noise[r] = rng.standard_normal(dim)
            stochastic[r] = rng.random() < self.rate
        actions = np.where(stochastic[:, None], means + self.std * noise, means)
        a["obs"][rows, t] = obs
        a["actions"][rows, t] = actions
        a["stochastic"][rows, t] = stochastic
        a["log_probs"][rows, t] = self.log_norm - 0.5 * (noise**2).sum(1) * stochastic
        return actions
