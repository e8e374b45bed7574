"""MILO from observations (docs/offline/README.md §5).

    input: behaviour dataset D_o (s, a, s'), dynamics ensemble {P̂_1..P̂_N} trained on it,
           observation-only expert set D_e (s, s') from the clip (expert_set.py)
    b(s, a) = max_{i,j} ‖P̂_i(s, a) − P̂_j(s, a)‖₂                        (SimEnv's info)
    optional: behaviour cloning of π on D_o                               (warm start)
    for k = 0, 1, ...:
        D_k  = rollouts of π_k in SimEnv (member = reset count mod N)
        f_k  = argmax_f E_{D_k}[f(s, s')] − E_{D_e}[f(s, s')]             (discriminators.py)
        c_k  = (1 − λ)·f_k(s, s') + λ·b(s, a)/b̄                           (eq. 4.5)
        π_{k+1} = NPG/TRPO step on the reward −c_k, value fit             (mimic.learn.trpo)

Logged per iteration: the IPM return Σ −f_k over a model episode and the model episode length
(Fig. 6.8), the mean bonus and cost; every `eval_every` iterations the deterministic policy
in the real env: DTW cost and episode length (Fig. 6.9).
"""

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mimic.env_ids import SIM_ENV_ID
from mimic.learn.bc import gaussian_nll
from mimic.learn.checkpoint import load_checkpoint, save_checkpoint
from mimic.learn.env_factory import ActionScaling, deepmimic_action_units, make_env, space_dims
from mimic.learn.networks import ValueFunction
from mimic.learn.policy import PolicySpec
from mimic.offline.config import MiloConfig
from mimic.offline.dataset import load_dataset
from mimic.offline.discriminators import NeuralCost, RFFCost, TransitionFeatures
from mimic.offline.expert_set import expert_transitions
from mimic.runs.rundir import RunDir

KIND = "milo"


def milo_cost(f: np.ndarray, bonus: np.ndarray, penalty: float) -> np.ndarray:
    """c = (1 − λ)·f + λ·b (eq. 4.5)."""
    return (1.0 - penalty) * f + penalty * bonus


def to_policy_units(actions: np.ndarray, scaling: ActionScaling) -> np.ndarray:
    """Env actions back in the policy's units (inverse of ActionScaling.to_env)."""
    return ((actions - scaling.mid) / scaling.half).astype(np.float32)


def behaviour_cloning(policy, obs, actions, epochs: int, batch: int, lr: float,
                      generator: torch.Generator) -> list[float]:  # fmt: skip
    """Maximum likelihood of the dataset's actions (mimic.learn.bc); the NLL per epoch."""
    opt = torch.optim.Adam([p for p in policy.parameters() if p.requires_grad], lr=lr)
    obs, actions = torch.as_tensor(obs), torch.as_tensor(actions)
    curve = []
    for _ in range(epochs):
        losses = []
        for idx in torch.randperm(len(obs), generator=generator).split(batch):
            loss = gaussian_nll(policy, obs[idx], actions[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
        curve.append(float(np.mean(losses)))
    return curve


def data_bonus_scale(ensemble_path, data: dict[str, np.ndarray], seed: int, n: int = 4096):
    """b̄: the mean bonus over (a sample of) the offline data. The bonus is in the model's
    normalised Δs units and the discriminator's f in its own; dividing b by b̄ makes b ≈ 1 on
    the data, so that λ means the same for every ensemble (our choice, not the thesis')."""
    from mimic.offline.dynamics import Ensemble, disagreement

    ensemble, _ = Ensemble.load(ensemble_path)
    idx = np.random.default_rng(seed).permutation(len(data["obs"]))[:n]
    b = disagreement(ensemble, torch.as_tensor(data["obs"][idx]),
                     torch.as_tensor(data["actions"][idx]))  # fmt: skip
    return max(float(b.mean()), 1e-8)


def build_policy(p, data: dict[str, np.ndarray], env_spec: dict[str, Any]):
    """The policy for the dataset's env, its normaliser fixed to the dataset's statistics."""
    env = make_env(env_spec["id"], env_spec["kwargs"])
    try:
        obs_dim, act_dim = space_dims(env)
        scaling = ActionScaling.for_space(env.action_space, env_spec["action_scaling"])
        units = deepmimic_action_units(env)
    finally:
        env.close()
    spec = PolicySpec.from_config(p, obs_dim, act_dim, scaling, units)
    policy = spec.build()
    policy.obs_norm.update(torch.as_tensor(data["obs"]))
    policy.obs_norm.max_samples.fill_(float(policy.obs_norm.count))  # frozen from here on
    return spec, policy, scaling


class Milo:
    def __init__(self, cfg: MiloConfig, run_dir: RunDir):
        from mimic.learn.trpo import TRPO

        self.cfg, self.run_dir = cfg, run_dir
        torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.dataset = load_dataset(cfg.dataset)
        env_spec = self.dataset.env
        self.env_spec = env_spec
        self.data = self.dataset.transitions()
        horizon = cfg.expert.horizon or env_spec["kwargs"].get("horizon")
        expert = expert_transitions(env_spec, cfg.expert.trajectories, horizon, cfg.seed + 17)
        self.features = TransitionFeatures(self.data["obs"])
        expert_x = self.features(expert["obs"], expert["next_obs"])
        d = cfg.discriminator
        if d.kind == "rff":
            self.disc: RFFCost | NeuralCost = RFFCost(expert_x, d.features, d.bandwidth, cfg.seed)
        else:
            self.disc = NeuralCost(expert_x, d.hidden, d.lr, d.steps_per_iter, d.batch_size,
                                   d.grad_penalty, cfg.seed)  # fmt: skip
        self.spec, self.policy, self.scaling = build_policy(cfg.policy, self.data, env_spec)
        self.value = ValueFunction(self.spec.obs_dim, cfg.policy.value_hidden,
                                   cfg.policy.activation, self.policy.obs_norm)  # fmt: skip
        self.learner = TRPO(self.policy, self.value, cfg.algo)
        self.bonus_scale = data_bonus_scale(cfg.dynamics, self.data, cfg.seed)
        self.iteration = -1
        self.sim_kwargs = {"ensemble": str(cfg.dynamics), "env_id": env_spec["id"],
                           "env_kwargs": env_spec["kwargs"]}  # fmt: skip

    def warm_start(self) -> list[float]:
        actions = to_policy_units(self.data["actions"], self.scaling)
        return behaviour_cloning(self.policy, self.data["obs"], actions,
                                 self.cfg.bc_warmstart_epochs, self.cfg.bc_batch_size,
                                 self.cfg.bc_lr, self.generator)  # fmt: skip

    def step(self, workers) -> dict[str, float]:
        cfg = self.cfg
        batch = workers.collect(self.policy, self.iteration + 1, 1.0)
        x = self.features(batch.obs, batch.next_obs)
        disc_stats = self.disc.update(x)
        f = self.disc(x)
        bonus = batch.extras["bonus"].reshape(len(batch)).astype(np.float64) / self.bonus_scale
        cost = milo_cost(f, bonus, cfg.penalty)
        stats = self.learner.update(batch, self.generator, rewards=-cost)
        self.iteration += 1
        return {
            "ipm_return": batch.mean_episode_sum(-f),
            "model_episode_length": float(np.mean(batch.episode_lengths))
            if batch.episode_lengths
            else float(len(batch)),
            "bonus_mean": float(bonus.mean()),  # in units of b̄
            "bonus_scale": self.bonus_scale,
            "cost_mean": float(cost.mean()),
            "f_mean": float(f.mean()),
            **disc_stats,
            **stats,
        }

    def evaluate(self) -> dict[str, float]:
        from mimic.learn.evaluate import evaluate_policy

        rec = evaluate_policy(self.policy, self.env_spec["id"], self.env_spec["kwargs"],
                              self.cfg.eval_episodes, self.cfg.seed + 1_000_003,
                              scaling=self.env_spec["action_scaling"])  # fmt: skip
        out = {"eval_length": rec["length"]["mean"], "eval_length_std": rec["length"]["std"]}
        if "dtw_cost" in rec:
            out.update(
                eval_dtw_cost=rec["dtw_cost"]["mean"], eval_dtw_cost_std=rec["dtw_cost"]["std"]
            )
        return out

    # -- checkpoints ---------------------------------------------------------------------
    def save(self) -> Path:
        path = self.run_dir.checkpoint_path(self.iteration)
        save_checkpoint(path, {
            "kind": KIND,
            "config": self.cfg.model_dump(mode="json"),
            "iteration": self.iteration,
            "wall_time": self.run_dir.wall_time(),
            "policy_spec": self.spec.to_dict(),
            "env": self.env_spec,
            "networks": {"policy": self.policy.state_dict(), "value": self.value.state_dict()},
            "optimisers": self.learner.optimiser_states(),
            "discriminator": self.disc.state(),
            "rng": {"torch": torch.get_rng_state(), "generator": self.generator.get_state()},
        })  # fmt: skip
        self.run_dir.mark_latest(path)
        return path

    def restore(self, path: Path) -> None:
        state = load_checkpoint(path)
        if state.get("kind") != KIND:
            raise ValueError(f"{path}: not a MILO checkpoint")
        self.policy.load_state_dict(state["networks"]["policy"])
        self.value.load_state_dict(state["networks"]["value"])
        self.learner.load_optimiser_states(state["optimisers"])
        self.disc.load_state(state["discriminator"])
        torch.set_rng_state(state["rng"]["torch"])
        self.generator.set_state(state["rng"]["generator"])
        self.iteration = int(state["iteration"])
        self.run_dir.truncate_metrics_after(self.iteration)
        self.run_dir.resume_wall_time(float(state["wall_time"]))


def run_milo(
    cfg: MiloConfig,
    run_dir: RunDir,
    should_stop: Callable[[], bool] = lambda: False,
    on_step: Callable[[int, dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    from mimic.learn.config import RolloutConfig
    from mimic.learn.rollout import Sampler
    from mimic.runs.context import JobStopped

    run_dir.path.mkdir(parents=True, exist_ok=True)
    milo = Milo(cfg, run_dir)
    latest = run_dir.latest_checkpoint()
    if latest is not None:
        milo.restore(latest)
    else:
        run_dir.truncate_metrics_after(-1)
        if cfg.bc_warmstart_epochs:
            from mimic.learn.evaluate import write_eval_record

            write_eval_record(run_dir, "bc_warmstart", {"nll_per_epoch": milo.warm_start()})
    rollout = RolloutConfig(samples_per_iter=cfg.samples_per_iter, num_envs=cfg.num_envs)
    workers = Sampler(SIM_ENV_ID, milo.sim_kwargs, milo.env_spec["action_scaling"], cfg.seed,
                      rollout, milo.spec, ["bonus"])  # fmt: skip
    try:
        while milo.iteration + 1 < cfg.iterations:
            row = milo.step(workers)
            k = milo.iteration
            last = k + 1 == cfg.iterations
            if (k + 1) % cfg.eval_every == 0 or last or k == 0:
                row.update(milo.evaluate())
            run_dir.log_metrics(k, row)
            run_dir.progress(k + 1, cfg.iterations, "iterations")
            if on_step:
                on_step(k, row)
            if (k + 1) % cfg.checkpoint_every == 0 or last:
                milo.save()
            if should_stop():
                raise JobStopped(str(milo.save()))
    finally:
        workers.close()
    rows = run_dir.read_metrics()
    evals = [r for r in rows if "eval_length" in r]
    return {
        "iterations": milo.iteration + 1,
        "ipm_return_first": rows[0]["ipm_return"] if rows else None,
        "ipm_return_last": rows[-1]["ipm_return"] if rows else None,
        "eval_dtw_cost": evals[-1].get("eval_dtw_cost") if evals else None,
        "eval_length": evals[-1]["eval_length"] if evals else None,
    }
