"""A slot group whose slots are the rows of one batched humanoid env (mimic/envs/vector.py).

The same samples as SlotGroup's one env per slot (mimic/learn/env_slots.py), with one
`step` per time step for the whole group: the physics of all rows on MuJoCo's C threads, the
per-step math compiled over the rows. The batched env gives each row the numbers of a single
env, resets it within the step (SAME_STEP: the ended episode's last observation and info in
final_obs/final_info) and seeds row j's first reset as a single env's reset(seed) with the
seed SlotGroup draws for slot lo + j.

With finish_episodes a slot that has stopped waits while the others finish: each step
advances only the active rows (the batched env's masked step leaves the others untouched), so
a stopped slot's next iteration continues exactly where it stopped.
"""

import json
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from mimic.learn.acting import (
    EPISODE_METRICS,
    CollectClock,
    Exploration,
    env_seed,
    new_summary,
)
from mimic.learn.env_config import EnvOptions
from mimic.learn.env_factory import ActionScaling
from mimic.learn.networks import GaussianPolicy


def _at_step(info: dict[str, Any], key: str, active: np.ndarray, ended: np.ndarray):
    """Per active row the value `key` had at this step (an ended episode's is in final_info;
    the top-level one is then the new episode's)."""
    final = info.get("final_info", {})
    values = np.array(info[key][active] if key in info else final[key][active])
    if ended.any():
        values[ended] = final[key][active[ended]]
    return values


class VectorSlotGroup:
    """Env slots [lo, hi) of a run as the rows of one batched env, sampled into the shared
    arrays."""

    def __init__(
        self,
        env_id: str,
        kwargs: Any,
        scaling: str,
        seed: int,
        lo: int,
        hi: int,
        arrays: dict[str, np.ndarray],
        info_keys: list[str],
        threads: int = 1,
    ):
        import mimic.envs  # noqa: F401  (registers the ids)

        self.seed, self.lo, self.hi = seed, lo, hi
        self.a, self.info_keys = arrays, info_keys
        n = hi - lo
        options = kwargs.gym_kwargs() if isinstance(kwargs, EnvOptions) else dict(kwargs or {})
        self.env = gym.make_vec(
            env_id, num_envs=n, vectorization_mode="vector_entry_point", nthread=threads, **options
        ).unwrapped
        self.scaling = ActionScaling.for_space(self.env.single_action_space, scaling)
        self.rngs = [np.random.default_rng([seed, i]) for i in range(lo, hi)]
        # float64 sums, one addition per step: the same numbers as SlotGroup's Python floats
        self.ep_return = np.zeros(n)
        self.ep_length = np.zeros(n, dtype=np.int64)
        self.env_actions = np.zeros(self.env.action_space.shape)
        obs, _ = self.env.reset(seed=[env_seed([seed, i]) for i in range(lo, hi)])
        self.a["obs_now"][lo:hi] = obs

    @torch.inference_mode()
    def collect(
        self,
        policy: GaussianPolicy,
        iteration: int,
        rate: float,
        steps: int,
        finish_episodes: bool,
        extra_cap: int,
    ) -> dict[str, list]:
        """One iteration, as SlotGroup.collect."""
        a, lo, n, env = self.a, self.lo, self.hi - self.lo, self.env
        summary = new_summary(n)
        summary["starts"] = [[] for _ in range(n)]  # Episode ends of start_weights.py
        a["dropped"][lo : self.hi] = False
        ep_first = np.zeros(n, dtype=np.int64)
        clock = CollectClock()
        explore = Exploration(policy, rate, clock)
        terms: list[str] | None = None  # the info's reward_* keys, from the first step
        active, t = np.arange(n), 0
        while active.size:
            rows = active + lo
            actions = explore.act(a, rows, [self.rngs[j] for j in active], t)
            self.env_actions[active] = self.scaling.to_env(actions)
            mask = None if active.size == n else np.isin(np.arange(n), active)
            obs, reward, terminated, truncated, info = clock.env(
                env.step, self.env_actions, active=mask
            )
            ended = (terminated | truncated)[active]
            next_obs = obs[active]
            for r in np.flatnonzero(ended):
                next_obs[r] = info["final_obs"][active[r]]
            a["next_obs"][rows, t] = next_obs
            a["rewards"][rows, t] = reward[active]
            a["terminated"][rows, t] = terminated[active]
            a["episode_end"][rows, t] = ended
            for k in self.info_keys:
                a[f"extra/{k}"][rows, t] = _at_step(info, k, active, ended)
            if terms is None:
                keys = {*info, *info.get("final_info", {})}
                terms = sorted(k for k in keys if k.startswith("reward_"))
                term_sums = np.zeros((n, len(terms)))
            for c, k in enumerate(terms):
                term_sums[active, c] += _at_step(info, k, active, ended)
            self.ep_return[active] += reward[active]
            self.ep_length[active] += 1
            a["obs_now"][rows] = obs[active]  # where an episode ended: the next one's first
            for r in np.flatnonzero(ended):
                self._episode_end(int(active[r]), t, info["final_info"], summary, ep_first)
            if t + 1 >= steps:
                stop = ended | (not finish_episodes) | (t + 1 >= steps + extra_cap)
                a["episode_end"][rows[stop], t] = True  # ended here, or cut here
                a["length"][rows[stop]] = t + 1
                active = active[~stop]
            t += 1
        for j in range(n):
            if terms:
                summary["term_sums"][j] = {k: float(term_sums[j, c]) for c, k in enumerate(terms)}
                summary["term_counts"][j] = dict.fromkeys(terms, int(a["length"][lo + j]))
        summary["timing"] = clock.times()
        return summary

    def _episode_end(self, j: int, t: int, final: dict, summary: dict, ep_first) -> None:
        i = self.lo + j
        if final["valid"][j]:
            summary["returns"][j].append(float(self.ep_return[j]))
            summary["lengths"][j].append(int(self.ep_length[j]))
            for k in EPISODE_METRICS:
                if k in final and final[f"_{k}"][j]:
                    summary["metrics"][j].setdefault(k, []).append(float(final[k][j]))
            if "start_bin" in final and final["_start_bin"][j]:
                bins = (int(final["start_bin"][j]), int(final["end_bin"][j]))
                failed, length = bool(final["failed"][j]), int(self.ep_length[j])
                summary["starts"][j].append((*bins, failed, length))
        else:  # a diverged simulation: its steps are left out, as DeepMimic drops the path
            self.a["dropped"][i, ep_first[j] : t + 1] = True
            summary["invalid"][j] += 1
        ep_first[j] = t + 1
        self.ep_return[j], self.ep_length[j] = 0.0, 0

    def set_start_weights(self, weights: list[float]) -> None:
        self.env.set_start_weights(weights)

    def states(self) -> list[dict[str, Any]]:
        """Per slot what its next iteration depends on, in SlotGroup.states()' format (a run
        may resume on either path)."""
        out = []
        for j, rng in enumerate(self.rngs):
            episode = self.env.get_state(j)
            env = {"np_random": episode.pop("np_random"), "elapsed_steps": "{}", "env": episode}
            out.append(
                {
                    "env": env,
                    "rng": json.dumps(rng.bit_generator.state),
                    "obs": self.a["obs_now"][self.lo + j].copy(),
                    "ep_return": float(self.ep_return[j]),
                    "ep_length": int(self.ep_length[j]),
                }
            )
        return out

    def restore(self, states: list[dict[str, Any]]) -> None:
        for j, state in enumerate(states):
            env = state["env"]
            if json.loads(env["elapsed_steps"]):
                raise ValueError("a batched env's slot has no TimeLimit wrapper to restore")
            self.env.set_state(j, {**env["env"], "np_random": env["np_random"]})
            self.rngs[j].bit_generator.state = json.loads(state["rng"])
            self.a["obs_now"][self.lo + j] = state["obs"]
            self.ep_return[j] = float(state["ep_return"])
            self.ep_length[j] = int(state["ep_length"])

    def close(self) -> None:
        self.env.close()
