"""The training run loop: rollouts, learner updates, metrics, checkpoints, exact resume.

Per iteration k: collect `samples_per_iter` samples with the current policy, update the
learner, then the observation normaliser, append one metrics row with step k, and every
`checkpoint_every` iterations (and at the end, or when asked to stop) save everything the
next iteration depends on. Resuming from the checkpoint of iteration k continues at k+1 and,
on CPU with a fixed seed, writes the rows an uninterrupted run would have written.

A warm start (cfg.warm_start) begins a fresh run from a trained policy: its weights and
normaliser are loaded before iteration 0, and the actor stays fixed for the first
`critic_iterations` while the fresh critic learns that policy's values.
"""

import copy
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mimic.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from mimic.learn.config import STORED_CONFIG, TrainConfig
from mimic.learn.evaluate import evaluate_policy, write_eval_record
from mimic.learn.learners import build_learner
from mimic.learn.networks import ValueFunction
from mimic.learn.policy import read_policy, spec_for_run
from mimic.learn.rollout import Sampler
from mimic.learn.start_weights import StartWeights
from mimic.runs.rundir import RunDir


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device 'cuda' asked for, but torch sees no CUDA device")
    return torch.device(name)


class TrainingStopped(Exception):
    """Stopped on request after writing a checkpoint; carries that checkpoint's path."""


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


# what measures the machine rather than the run: a resumed run writes the same metrics as one
# never stopped except these
WALL_CLOCK_METRICS = frozenset(
    {"wall_time", "samples_per_s", "rollout_samples_per_s", "iteration_s"}
)


def reproducible(row: dict[str, Any]) -> dict[str, Any]:
    """A metrics row without its wall-clock figures (WALL_CLOCK_METRICS and time/*)."""
    return {
        k: v for k, v in row.items() if k not in WALL_CLOCK_METRICS and not k.startswith("time/")
    }


def timing_metrics(batch, collect_s: float, update_s: float, iteration_s: float, cpu_s: float):
    """Where an iteration's time went, in µs per sample: the rollout groups' time in the env
    (steps and resets), the policy's forwards and the sampler's own bookkeeping, summed over
    the groups (core time: the groups run at once); the wall-clock of the collect, of the
    update and of the rest of the loop; and idle, the cores' time that neither the learner
    (CPU time `cpu_s`) nor a worker process used."""
    us, t = 1e6 / len(batch), batch.timing
    cores = len(os.sched_getaffinity(0))
    return {
        "time/env_us": t["env"] * us,
        "time/forward_us": t["forward"] * us,
        "time/sampler_us": (t["busy"] - t["env"] - t["forward"]) * us,
        "time/collect_us": collect_s * us,
        "time/update_us": update_s * us,
        "time/other_us": (iteration_s - collect_s - update_s) * us,
        "time/idle_us": max(cores * iteration_s - cpu_s - t["worker_cpu"], 0.0) * us,
    }


class Trainer:
    def __init__(self, cfg: TrainConfig, run_dir: RunDir):
        self.cfg, self.run_dir = cfg, run_dir
        torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.spec, _ = spec_for_run(cfg)
        self.policy = self.spec.build()
        self.value = ValueFunction(
            self.spec.obs_dim, cfg.policy.value_hidden, cfg.policy.activation, self.policy.obs_norm
        )
        self.device = resolve_device(cfg.device)
        # rollouts and evaluation act with a CPU copy, refreshed after every update
        self.actor = self.policy
        if self.device.type != "cpu":
            self.actor = copy.deepcopy(self.policy)
            self.policy.to(self.device)
            self.value.to(self.device)
        self.learner = build_learner(cfg, self.policy, self.value)
        self.iteration = -1  # last finished iteration
        self.samples = 0
        self.lineage: list[dict[str, Any]] = []  # the policies a warm start began from
        self.sampler: Sampler | None = None
        if self.learner.needs_rollouts:
            self.sampler = Sampler(
                cfg.env.id,
                cfg.env.kwargs,
                cfg.env.action_scaling,
                cfg.seed,
                cfg.rollout,
                self.spec,
                self.learner.info_keys,
            )
        weighting = cfg.rollout.start_weighting  # failure-weighted starts (start_weights.py)
        self.start_weights = None
        if weighting is not None and self.sampler is not None:
            kwargs = cfg.env.kwargs
            self.start_weights = StartWeights.for_motion(
                weighting, kwargs.motion, kwargs.control_hz
            )

    # -- checkpoints ---------------------------------------------------------------------
    def save(self) -> Path:
        payload: dict[str, Any] = {
            "kind": "train",
            "config": self.cfg.model_dump(mode="json"),
            "iteration": self.iteration,
            "samples": self.samples,
            "wall_time": self.run_dir.wall_time(),
            "networks": {k: m.state_dict() for k, m in self.learner.networks().items()},
            "optimisers": self.learner.optimiser_states(),
            "learner": self.learner.extra_state(),
            "rng": {"torch": torch.get_rng_state(), "generator": self.generator.get_state()},
            "envs": self.sampler.states() if self.sampler else [],
            "start_weights": self.start_weights.state_dict() if self.start_weights else None,
            "lineage": self.lineage,
        }
        path = self.run_dir.checkpoint_path(self.iteration)
        save_checkpoint(path, payload)
        self.run_dir.mark_latest(path)
        keep = self.cfg.keep_checkpoints
        if keep:  # AMP's replay buffers make each file ~180 MB
            for _, old in self.run_dir.checkpoint_files()[:-keep]:
                old.unlink()
        return path

    def restore(self, path: Path) -> None:
        state = load_checkpoint(path)
        if state.get("kind") != "train":
            raise CheckpointError(f"{path}: not a training checkpoint")
        saved = TrainConfig.model_validate(state["config"], context=STORED_CONFIG)
        # the samples do not depend on how the slots are spread over worker processes, nor on
        # whether (and on how many threads) a batched env steps them
        spread = {"num_workers": 0, "batched_env": True, "env_threads": 0}
        saved.rollout = saved.rollout.model_copy(update=spread)
        this = self.cfg.model_copy(update={"rollout": self.cfg.rollout.model_copy(update=spread)})
        for section in ("env", "algo", "policy", "rollout"):
            if getattr(saved, section) != getattr(this, section):
                raise CheckpointError(
                    f"{path}: its '{section}' config differs from this run's; resuming would "
                    "mix two experiments"
                )
        nets = self.learner.networks()
        for name, module in nets.items():
            try:
                module.load_state_dict(state["networks"][name])
            except (KeyError, RuntimeError) as e:
                raise CheckpointError(f"{path}: its {name} does not fit this run: {e}") from None
        self._sync_actor()
        self.learner.load_optimiser_states(state["optimisers"])
        self.learner.load_extra_state(state["learner"])
        torch.set_rng_state(state["rng"]["torch"])
        self.generator.set_state(state["rng"]["generator"])
        if self.sampler:
            self.sampler.restore(state["envs"])
        if self.start_weights:
            try:
                self.start_weights.load_state_dict(state["start_weights"])
            except (KeyError, TypeError, ValueError) as e:
                raise CheckpointError(f"{path}: its start weights do not fit: {e}") from None
        self.iteration = int(state["iteration"])
        self.samples = int(state["samples"])
        self.lineage = state.get("lineage", [])
        self.run_dir.truncate_metrics_after(self.iteration)
        self.run_dir.resume_wall_time(float(state["wall_time"]))

    def warm_start(self) -> None:
        """Load the policy (weights and normaliser) that cfg.warm_start names; a fresh run
        only: a resumed one has its own."""
        from mimic.errors import ConfigError
        from mimic.learn.shipped import lineage_of

        source = self.cfg.warm_start.policy
        try:
            _, spec, weights, path = read_policy(source)
        except (CheckpointError, FileNotFoundError) as e:
            raise ConfigError("warm_start.policy", str(e)) from None
        if spec != self.spec:
            theirs, ours = spec.to_dict(), self.spec.to_dict()
            differ = ", ".join(k for k in ours if ours[k] != theirs[k])
            raise ConfigError(
                "warm_start.policy",
                f"{source}: its policy differs from this run's in {differ}",
            )
        self.policy.load_state_dict(weights)
        self._sync_actor()
        self.lineage = lineage_of(path)

    def _ppo(self):
        return getattr(self.learner, "ppo", self.learner)  # AMP and GAIL wrap a PPO

    # -- the loop ------------------------------------------------------------------------
    def step(self) -> dict[str, float]:
        """One iteration; returns its metrics row (without step/wall_time)."""
        cfg = self.cfg
        t0, cpu0 = time.monotonic(), time.process_time()
        if self.sampler is None:  # offline learners (BC): no env steps
            metrics = self.learner.update(None, self.generator)
            self._sync_actor()
            self.samples += int(metrics.pop("samples"))
            self.iteration += 1
            return {"samples": float(self.samples), "iteration_s": time.monotonic() - t0, **metrics}
        rate = cfg.rollout.exploration.rate(self.samples)
        # one thread for the small per-step forwards: a second one would spin on the cores the
        # env workers step on; the update gets the configured threads
        torch.set_num_threads(1)
        if self.start_weights:
            self.sampler.set_start_weights(self.start_weights.probabilities())
        batch = self.sampler.collect(self.actor, self.iteration + 1, rate)
        torch.set_num_threads(cfg.torch_threads)
        collect_s = time.monotonic() - t0
        warm = cfg.warm_start
        frozen = warm is not None and self.iteration + 1 < warm.critic_iterations
        self._ppo().actor_frozen = frozen
        metrics = self.learner.update(batch, self.generator)
        update_s = time.monotonic() - t0 - collect_s
        # after the update, as DeepMimic does: the update sees the normaliser the samples
        # were drawn with (a changed one would shift every old action's log-probability)
        self.policy.obs_norm.update(torch.as_tensor(batch.obs, device=self.device))
        self._sync_actor()
        self.samples += len(batch)
        self.iteration += 1
        row = {
            "samples": float(self.samples),
            "iteration_samples": float(len(batch)),
            "episodes": float(len(batch.episode_returns)),
            "invalid_episodes": float(batch.invalid_episodes),
            "episode_return": _mean(batch.episode_returns),
            "episode_length": _mean([float(n) for n in batch.episode_lengths]),
            "reward_mean": float(batch.rewards.mean()),
            "exploration_rate": rate,
            "iteration_s": time.monotonic() - t0,
        }
        # end to end (sampling and update) and the rollout's rate alone
        row["samples_per_s"] = len(batch) / max(row["iteration_s"], 1e-9)
        row["rollout_samples_per_s"] = len(batch) / max(collect_s, 1e-9)
        cpu_s = time.process_time() - cpu0
        row.update(timing_metrics(batch, collect_s, update_s, row["iteration_s"], cpu_s))
        row.update({f"reward/{k}": v for k, v in batch.reward_terms.items()})
        row.update({f"episode_{k}": v for k, v in batch.episode_metrics.items()})
        if self.start_weights:
            row.update(self.start_weights.update(batch.episode_starts))
        row.update(metrics)
        if warm is not None:
            row["actor_frozen"] = float(frozen)
        return row

    def _sync_actor(self) -> None:
        if self.actor is not self.policy:
            self.actor.load_state_dict(self.policy.state_dict())

    def evaluate(self, name: str) -> dict[str, Any]:
        record = evaluate_policy(
            self.actor,
            self.cfg.env.id,
            self.cfg.env.kwargs.for_evaluation(),
            self.cfg.eval_episodes,
            scaling=self.cfg.env.action_scaling,
            seed=self.cfg.seed + 1_000_003,
            trajectory_frames=600,  # 20 s at 30 Hz
        )
        record.update(iteration=self.iteration, samples=self.samples)
        write_eval_record(self.run_dir, name, record)
        return record

    def close(self) -> None:
        if self.sampler:
            self.sampler.close()


def binding_limit(
    cfg: TrainConfig, iterations: int, samples: int, run_dir: RunDir
) -> tuple[float, float, str]:
    """(done, total, unit) of the limit nearest to ending the run: iterations, or the
    wall-clock or sample budget where one is set and further along."""
    limits = [(float(iterations), float(cfg.iterations), "iterations")]
    if cfg.max_wall_time_s:
        limits.append((round(run_dir.wall_time(), 1), cfg.max_wall_time_s, "s"))
    if cfg.max_samples:
        limits.append((float(samples), float(cfg.max_samples), "samples"))
    return max(limits, key=lambda limit: limit[0] / limit[1])


def budget_spent(cfg: TrainConfig, samples: int, run_dir: RunDir) -> str | None:
    """The name of the budget that ends the run now, if one does."""
    if cfg.max_wall_time_s and run_dir.wall_time() >= cfg.max_wall_time_s:
        return "max_wall_time_s"
    if cfg.max_samples and samples >= cfg.max_samples:
        return "max_samples"
    return None


def train(
    cfg: TrainConfig,
    run_dir: RunDir,
    should_stop: Callable[[], bool] = lambda: False,
    on_iteration: Callable[[int, dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume, if the run dir has a checkpoint) to cfg.iterations, or until the
    wall-clock or sample budget is spent; the result dict. Raises TrainingStopped after
    checkpointing when `should_stop()` turns true."""
    run_dir.path.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, run_dir)
    try:
        latest = run_dir.latest_checkpoint()
        if latest is not None:
            trainer.restore(latest)
        elif cfg.warm_start is not None:
            trainer.warm_start()
        stopped_by = budget_spent(cfg, trainer.samples, run_dir)  # a resumed, finished run
        while not stopped_by and trainer.iteration + 1 < cfg.iterations:
            row = trainer.step()
            run_dir.log_metrics(trainer.iteration, row)
            run_dir.progress(*binding_limit(cfg, trainer.iteration + 1, trainer.samples, run_dir))
            if on_iteration:
                on_iteration(trainer.iteration, row)
            last = trainer.iteration + 1 == cfg.iterations
            if cfg.eval_every and (trainer.iteration + 1) % cfg.eval_every == 0 and not last:
                trainer.evaluate(f"iter_{trainer.iteration:08d}")
            stopped_by = budget_spent(cfg, trainer.samples, run_dir)
            if (trainer.iteration + 1) % cfg.checkpoint_every == 0 or last or stopped_by:
                trainer.save()
            if should_stop():
                raise TrainingStopped(str(trainer.save()))
        final = trainer.evaluate("final") if cfg.eval_episodes else {}
        latest = run_dir.latest_checkpoint()
        rows = run_dir.read_metrics()
        returns = [r["episode_return"] for r in rows if "episode_return" in r]
        return {
            "iterations": trainer.iteration + 1,
            "samples": trainer.samples,
            "wall_time_s": round(run_dir.wall_time(), 3),
            "stopped_by": stopped_by,
            "checkpoint": latest.name if latest else None,
            "last_episode_return": returns[-1] if returns else None,
            "eval": {
                k: v for k, v in final.items() if not isinstance(v, list) and k != "trajectory"
            },
        }
    finally:
        trainer.close()
