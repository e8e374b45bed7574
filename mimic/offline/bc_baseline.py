"""Behaviour cloning on a behaviour dataset (docs/offline/README.md §1): the offline baseline.

Maximum likelihood of the dataset's actions (mimic.learn.bc's Gaussian NLL) by minibatch
Adam, one epoch = one pass; every `eval_every` epochs the deterministic policy runs in the
real env (DTW cost and length). Checkpoints are training checkpoints (kind "train", algo
bc), so `mimic eval`, `load_policy` and a dataset stage can use the cloned policy.
"""

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mimic.learn.bc import gaussian_nll
from mimic.learn.checkpoint import load_checkpoint, save_checkpoint
from mimic.learn.config import BCConfig, ExpertConfig, TrainConfig
from mimic.offline.config import BCStageConfig
from mimic.offline.dataset import load_dataset
from mimic.offline.milo import build_policy, to_policy_units
from mimic.runs.rundir import RunDir


def train_config_of(cfg: BCStageConfig, env_spec: dict[str, Any]) -> TrainConfig:
    """The equivalent `train` config, stored in the checkpoints."""
    algo = BCConfig(expert=ExpertConfig(source="dataset", path=str(cfg.dataset)),
                    batch_size=cfg.batch_size, lr=cfg.lr)  # fmt: skip
    return TrainConfig.model_validate({
        "env": env_spec, "algo": algo.model_dump(), "policy": cfg.policy.model_dump(),
        "iterations": cfg.epochs, "seed": cfg.seed,
    })  # fmt: skip


def run_bc(
    cfg: BCStageConfig,
    run_dir: RunDir,
    should_stop: Callable[[], bool] = lambda: False,
    on_step: Callable[[int, dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    from mimic.learn.evaluate import evaluate_policy
    from mimic.runs.context import JobStopped

    run_dir.path.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    generator = torch.Generator().manual_seed(cfg.seed)
    dataset = load_dataset(cfg.dataset)
    env = dataset.env
    data = dataset.transitions()
    spec, policy, scaling = build_policy(cfg.policy, data, env)
    train_cfg = train_config_of(cfg, env).model_dump(mode="json")
    opt = torch.optim.Adam([p for p in policy.parameters() if p.requires_grad], lr=cfg.lr)
    obs = torch.as_tensor(data["obs"])
    actions = torch.as_tensor(to_policy_units(data["actions"], scaling))
    epoch = -1

    def save() -> Path:
        path = run_dir.checkpoint_path(epoch)
        save_checkpoint(path, {
            "kind": "train", "config": train_cfg, "iteration": epoch,
            "samples": len(obs) * (epoch + 1), "wall_time": run_dir.wall_time(),
            "networks": {"policy": policy.state_dict()}, "optimisers": {"policy": opt.state_dict()},
            "rng": {"torch": torch.get_rng_state(), "generator": generator.get_state()},
        })  # fmt: skip
        run_dir.mark_latest(path)
        return path

    latest = run_dir.latest_checkpoint()
    if latest is not None:
        state = load_checkpoint(latest)
        policy.load_state_dict(state["networks"]["policy"])
        opt.load_state_dict(state["optimisers"]["policy"])
        torch.set_rng_state(state["rng"]["torch"])
        generator.set_state(state["rng"]["generator"])
        epoch = int(state["iteration"])
        run_dir.truncate_metrics_after(epoch)
        run_dir.resume_wall_time(float(state["wall_time"]))
    else:
        run_dir.truncate_metrics_after(-1)
    while epoch + 1 < cfg.epochs:
        losses = []
        for idx in torch.randperm(len(obs), generator=generator).split(cfg.batch_size):
            loss = gaussian_nll(policy, obs[idx], actions[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
        epoch += 1
        with torch.no_grad():
            mse = (policy.mean_action(obs) - actions).pow(2).mean().item()
        row = {"bc_nll": float(np.mean(losses)), "bc_action_mse": mse}
        last = epoch + 1 == cfg.epochs
        if (epoch + 1) % cfg.eval_every == 0 or last:
            policy.eval()
            rec = evaluate_policy(policy, env["id"], env["kwargs"], cfg.eval_episodes,
                                  cfg.seed + 1_000_003, scaling=env["action_scaling"])  # fmt: skip
            row["eval_length"] = rec["length"]["mean"]
            if "dtw_cost" in rec:
                row["eval_dtw_cost"] = rec["dtw_cost"]["mean"]
        run_dir.log_metrics(epoch, row)
        run_dir.progress(epoch + 1, cfg.epochs, "epochs")
        if on_step:
            on_step(epoch, row)
        if last or should_stop():
            path = save()
            if not last:
                raise JobStopped(str(path))
    rows = run_dir.read_metrics()
    evals = [r for r in rows if "eval_length" in r]
    return {
        "epochs": epoch + 1,
        "transitions": int(len(obs)),
        "bc_nll": rows[-1]["bc_nll"] if rows else None,
        "eval_dtw_cost": evals[-1].get("eval_dtw_cost") if evals else None,
        "eval_length": evals[-1]["eval_length"] if evals else None,
    }
