"""Groups of env slots that sample whole iterations straight into shared arrays.

The sampler (mimic/learn/rollout.py) owns N env slots, split into groups: one in the
learner's process, or one per worker process. A `SlotGroup` holds slots [lo, hi), their envs
and their exploration generators, and a policy; per step it runs the policy over its active
slots' observations (one batched forward, in chunks of FORWARD_ROWS rows), draws each slot's
noise from that slot's generator, steps the envs and writes every sample into the slot's row
of the shared arrays. A worker group runs a whole iteration on one request: the policy's
weights go out (the policy is built from its PolicySpec, mimic/learn/policy.py, so the
normaliser's settings are the learner's), and only what is known at episode ends (return,
length, the env's episode metrics) and the reward terms' sums come back as Python objects.
Workers are spawned (no forked torch/MuJoCo state). For the humanoid ids a group's slots
are the rows of one batched env instead (mimic/learn/vector_slots.py, `make_group`), with
the same samples.

A slot's samples depend only on the run's seed, the slot's index and the policy: every
forward has exactly FORWARD_ROWS rows (zero-padded), so a row's floating-point result does
not depend on how many slots, or which, share the forward, and the slots may be spread over
any number of processes. Seeding, per slot i of a run with seed s: the env's first reset
takes a seed drawn from SeedSequence([s, i]), the exploration generator is
default_rng([s, i]); an env whose state cannot be saved (mimic/learn/snapshot.py) starts a
fresh episode every iteration k, seeded from [s, i, k].
"""

import json
import multiprocessing as mp
from typing import Any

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
from mimic.learn.env_factory import ActionScaling, make_env
from mimic.learn.networks import GaussianPolicy
from mimic.learn.policy import PolicySpec
from mimic.learn.snapshot import SnapshotUnsupported, get_env_state, set_env_state

_ALIGN = 64


class SharedArrays:
    """Named numpy arrays in one block of shared memory, to attach to in a worker process."""

    def __init__(self, layout: dict[str, tuple[tuple[int, ...], str]], ctx=None):
        self.layout = layout
        self.offsets: dict[str, int] = {}
        size = 0
        for name, (shape, dtype) in layout.items():
            self.offsets[name] = size
            nbytes = int(np.prod(shape)) * np.dtype(dtype).itemsize
            size += -(-nbytes // _ALIGN) * _ALIGN
        self.raw = (ctx or mp.get_context("spawn")).RawArray("b", max(size, 1))
        self.arrays = self._views()

    def _views(self) -> dict[str, np.ndarray]:
        buf = memoryview(self.raw).cast("B")
        return {
            name: np.frombuffer(
                buf, dtype=dtype, count=int(np.prod(shape)), offset=self.offsets[name]
            ).reshape(shape)
            for name, (shape, dtype) in self.layout.items()
        }

    def __getstate__(self):  # pickled only to spawn a worker: the block travels as a handle
        return {"layout": self.layout, "offsets": self.offsets, "raw": self.raw}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.arrays = self._views()


def sample_layout(
    num_envs: int, capacity: int, obs_dim: int, act_dim: int, extras: dict[str, int]
) -> dict[str, tuple[tuple[int, ...], str]]:
    """Per slot its current observation and its steps this iteration; per slot and step what
    the step was and gave."""
    n, t = num_envs, capacity
    layout = {
        "obs_now": ((n, obs_dim), "float32"),
        "length": ((n,), "int64"),
        "obs": ((n, t, obs_dim), "float32"),
        "actions": ((n, t, act_dim), "float32"),
        "stochastic": ((n, t), "bool"),
        "log_probs": ((n, t), "float32"),
        "rewards": ((n, t), "float64"),
        "next_obs": ((n, t, obs_dim), "float32"),
        "terminated": ((n, t), "bool"),
        "episode_end": ((n, t), "bool"),
        "dropped": ((n, t), "bool"),  # steps of an episode the env flagged invalid
    }
    layout.update({f"extra/{k}": ((n, t, d), "float32") for k, d in extras.items()})
    return layout


def make_group(*args, threads: int | None = None):
    """The slot group of (env_id, kwargs, scaling, seed, lo, hi, arrays, info_keys): the rows
    of one batched env on `threads` MuJoCo threads where the env id has one (the humanoid
    ids) and threads is given, else one env per slot."""
    env_id, kwargs = args[0], args[1]
    if threads is not None and has_vector_env(env_id, kwargs):
        from mimic.learn.vector_slots import VectorSlotGroup  # imports MuJoCo's batch

        return VectorSlotGroup(*args, threads=threads)
    return SlotGroup(*args)


def has_vector_env(env_id: str, kwargs: Any) -> bool:
    if not env_id.startswith("mimic/"):
        return False
    import gymnasium as gym

    import mimic.envs  # noqa: F401  (registers the ids and their batched envs)

    options = kwargs.gym_kwargs() if isinstance(kwargs, EnvOptions) else dict(kwargs or {})
    unbatched = options.get("kinematic") or options.get("render_mode") is not None
    return gym.spec(env_id).vector_entry_point is not None and not unbatched


class SlotGroup:
    """Env slots [lo, hi) of a run, sampled into the shared arrays."""

    def __init__(
        self,
        env_id: str,
        kwargs: dict,
        scaling: str,
        seed: int,
        lo: int,
        hi: int,
        arrays: dict[str, np.ndarray],
        info_keys: list[str],
    ):
        self.seed, self.lo, self.hi = seed, lo, hi
        self.a = arrays
        self.info_keys = info_keys
        self.envs = [make_env(env_id, kwargs) for _ in range(lo, hi)]
        self.scaling = ActionScaling.for_space(self.envs[0].action_space, scaling)
        self.rngs = [np.random.default_rng([seed, i]) for i in range(lo, hi)]
        self.ep_return = [0.0] * (hi - lo)
        self.ep_length = [0] * (hi - lo)
        self.ep_first = [0] * (hi - lo)  # column of this iteration where the episode began
        self.clock = CollectClock()  # the current collect's, see collect
        for j in range(hi - lo):
            self._reset(j, seed=env_seed([seed, lo + j]))
        try:
            get_env_state(self.envs[0])
            self.persistent = True
        except SnapshotUnsupported:
            self.persistent = False

    def _reset(self, j: int, seed: int | None = None) -> None:
        obs, _ = self.clock.env(self.envs[j].reset, seed=seed)
        self.a["obs_now"][self.lo + j] = obs
        self.ep_return[j], self.ep_length[j] = 0.0, 0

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
        """One iteration: each slot steps `steps` times, or with finish_episodes on to its
        episode's end (at most `extra_cap` more); a stop inside an episode is marked as an
        episode end (bootstrapped like a truncation). Returns the per-slot summary."""
        a, lo, n = self.a, self.lo, self.hi - self.lo
        self.clock = CollectClock()
        if not self.persistent:
            for j in range(n):
                self._reset(j, seed=env_seed([self.seed, lo + j, iteration]))
        summary = new_summary(n)
        summary["starts"] = [[] for _ in range(n)]  # Episode ends of start_weights.py
        a["dropped"][lo : self.hi] = False
        self.ep_first = [0] * n
        explore = Exploration(policy, rate, self.clock)
        active, t = list(range(n)), 0
        while active:
            rows = np.asarray(active) + lo
            actions = explore.act(a, rows, [self.rngs[j] for j in active], t)
            env_actions = self.scaling.to_env(actions)
            still = []
            for r, j in enumerate(active):
                ended = self._step(j, t, env_actions[r], summary)
                if t + 1 >= steps and (not finish_episodes or ended or t + 1 >= steps + extra_cap):
                    a["episode_end"][lo + j, t] = True  # ended here, or cut here
                    a["length"][lo + j] = t + 1
                else:
                    still.append(j)
            active, t = still, t + 1
        summary["timing"] = self.clock.times()
        return summary

    def _step(self, j: int, t: int, action: np.ndarray, summary: dict[str, list]) -> bool:
        """Step slot j's env with `action` (in the env's units); write what it gave at column
        t; True if its episode ended."""
        a, i, env = self.a, self.lo + j, self.envs[j]
        next_obs, reward, terminated, truncated, info = self.clock.env(env.step, action)
        ended = bool(terminated or truncated)
        a["next_obs"][i, t] = next_obs
        a["rewards"][i, t] = reward
        a["terminated"][i, t] = terminated
        a["episode_end"][i, t] = ended
        for k in self.info_keys:
            a[f"extra/{k}"][i, t] = info[k]
        sums, counts = summary["term_sums"][j], summary["term_counts"][j]
        for k, v in info.items():
            if k.startswith("reward_") and np.isscalar(v):
                sums[k] = sums.get(k, 0.0) + float(v)
                counts[k] = counts.get(k, 0) + 1
        self.ep_return[j] += float(reward)
        self.ep_length[j] += 1
        if not ended:
            a["obs_now"][i] = next_obs
            return False
        if info.get("valid", True):
            summary["returns"][j].append(self.ep_return[j])
            summary["lengths"][j].append(self.ep_length[j])
            for k in EPISODE_METRICS:
                if k in info:
                    summary["metrics"][j].setdefault(k, []).append(float(info[k]))
            if "start_bin" in info:  # the env draws its starts by the learner's weights
                bins = (int(info["start_bin"]), int(info["end_bin"]))
                summary["starts"][j].append((*bins, bool(info["failed"]), self.ep_length[j]))
        else:  # a diverged simulation: its steps are left out, as DeepMimic drops the path
            a["dropped"][i, self.ep_first[j] : t + 1] = True
            summary["invalid"][j] += 1
        self.ep_first[j] = t + 1
        self._reset(j)
        return True

    def set_start_weights(self, weights: list[float]) -> None:
        """The start-bin weights of the slots' later resets (mimic/learn/start_weights.py)."""
        for env in self.envs:
            env.unwrapped.set_start_weights(weights)

    def states(self) -> list[dict[str, Any]]:
        """Per slot what its next iteration depends on: the env's exact state, the current
        observation, the running episode and the exploration generator."""
        return [
            {
                "env": get_env_state(env) if self.persistent else {},
                "rng": json.dumps(rng.bit_generator.state),
                "obs": self.a["obs_now"][self.lo + j].copy(),
                "ep_return": self.ep_return[j],
                "ep_length": self.ep_length[j],
            }
            for j, (env, rng) in enumerate(zip(self.envs, self.rngs, strict=True))
        ]

    def restore(self, states: list[dict[str, Any]]) -> None:
        for j, (env, state) in enumerate(zip(self.envs, states, strict=True)):
            if self.persistent:
                set_env_state(env, state["env"])
            self.rngs[j].bit_generator.state = json.loads(state["rng"])
            self.a["obs_now"][self.lo + j] = state["obs"]
            self.ep_return[j] = float(state["ep_return"])
            self.ep_length[j] = int(state["ep_length"])

    def close(self) -> None:
        for env in self.envs:
            env.close()


class LocalGroup:
    """A slot group in the learner's process, acting with the learner's own policy."""

    def __init__(self, *args, threads: int | None = None):
        self.group = make_group(*args, threads=threads)
        self._summary: dict[str, list] | None = None

    def start_collect(self, policy: GaussianPolicy, args: tuple) -> None:
        self._summary = self.group.collect(policy, *args)

    def finish_collect(self) -> dict[str, list]:
        return self._summary

    def call(self, method: str, *args) -> Any:
        return getattr(self.group, method)(*args)

    def close(self) -> None:
        self.group.close()


def _worker_main(conn, spec: PolicySpec, group_args: tuple, shared: SharedArrays) -> None:
    torch.set_num_threads(1)
    try:
        env_id, kwargs, scaling, seed, lo, hi, info_keys, threads = group_args
        args = (env_id, kwargs, scaling, seed, lo, hi, shared.arrays, info_keys)
        group = make_group(*args, threads=threads)
        policy = spec.build()
    except Exception as e:  # reported to the learner, which raises it
        conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ok", None))
    while True:
        method, args = conn.recv()
        try:
            if method == "collect":
                weights, collect_args = args
                policy.load_state_dict({k: torch.from_numpy(v) for k, v in weights.items()})
                conn.send(("ok", group.collect(policy, *collect_args)))
            elif method == "close":
                group.close()
                conn.send(("ok", None))
                return
            else:
                conn.send(("ok", getattr(group, method)(*args)))
        except Exception as e:
            conn.send(("error", f"{type(e).__name__}: {e}"))


class ProcessGroup:
    """A slot group in a worker process, acting with a copy of the policy."""

    def __init__(self, ctx, spec: PolicySpec, group_args: tuple, shared: SharedArrays):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(
            target=_worker_main, args=(child, spec, group_args, shared), daemon=True
        )
        self.proc.start()
        child.close()

    def _recv(self) -> Any:
        try:
            status, value = self.conn.recv()
        except (EOFError, OSError):
            raise RuntimeError(
                f"rollout worker {self.proc.pid} exited (exit code {self.proc.exitcode})"
            ) from None
        if status != "ok":
            raise RuntimeError(f"rollout worker failed: {value}")
        return value

    def ready(self) -> None:
        self._recv()

    def start_collect(self, policy: GaussianPolicy, args: tuple) -> None:
        weights = {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}
        self.conn.send(("collect", (weights, args)))

    def finish_collect(self) -> dict[str, list]:
        return self._recv()

    def call(self, method: str, *args) -> Any:
        self.conn.send((method, args))
        return self._recv()

    def close(self) -> None:
        try:
            self.call("close")
        except (RuntimeError, OSError):
            pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
