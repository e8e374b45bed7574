"""The offline stages as job run functions `run(config, ctx) -> result` (mimic.jobs).

Each writes a run directory (docs/run-directory.md); its main output is the newest file in
checkpoints/, so the service stores it, offers it for download, and a later stage names it
by `job:ID`:

    dataset   checkpoints/ckpt_<episodes>.pt (the dataset), minari/ (the same in Minari's
              format), eval/behaviour.json (per checkpoint, Fig. 6.3), eval/dataset.json
              (Table 6.1 + Fig. 6.4 histograms), eval/termination.json (the model-state
              fall detector against the simulator's fall flag)
    dynamics  checkpoints/ckpt_<epoch>.pt (the ensemble), metrics train/val loss (Fig. 6.6),
              eval/replay.json (Fig. 6.7)
    milo      checkpoints (policy, value, discriminator), metrics (Fig. 6.8, 6.9)
    bc        checkpoints (a `train` checkpoint of the cloned policy), metrics (Fig. 6.5)

dynamics, milo and bc resume from their last checkpoint after a stop (SIGTERM); a stopped
dataset stage keeps nothing and collects afresh when run again.
"""

from typing import Any

import numpy as np

from mimic.errors import ConfigError
from mimic.offline.config import BCStageConfig, DatasetConfig, DynamicsConfig, MiloConfig


def run_dataset(cfg: DatasetConfig, ctx) -> dict[str, Any]:
    from mimic.learn.env_factory import make_env
    from mimic.learn.evaluate import write_eval_record
    from mimic.offline.dataset import build_dataset, episode_statistics
    from mimic.offline.minari_io import write_minari
    from mimic.offline.model_termination import PredictedTermination, agreement

    run_dir = ctx.run_dir
    run_dir.path.mkdir(parents=True, exist_ok=True)
    run_dir.truncate_metrics_after(-1)
    try:
        dataset, records = build_dataset(cfg, ctx.progress, ctx.should_stop, run_dir.log_metrics)
    except ValueError as e:
        field = "cost_band" if "no checkpoint inside" in str(e) else "behaviour"
        raise ConfigError(field, str(e)) from None
    write_eval_record(run_dir, "behaviour", {"checkpoints": records})
    stats = episode_statistics(dataset.episodes, cfg.histogram_bins)
    write_eval_record(run_dir, "dataset", stats)
    env = make_env(dataset.env["id"], dataset.env["kwargs"])
    try:
        detector = PredictedTermination(env)
    finally:
        env.close()
    t = dataset.transitions()
    term = agreement(detector.fallen(t["next_obs"]), t["fallen"])
    write_eval_record(run_dir, "termination", term)
    path = run_dir.checkpoint_path(len(dataset.episodes))
    dataset.save(path)
    run_dir.mark_latest(path)
    motion = str(dataset.env["kwargs"].get("motion", "clip"))
    write_minari(dataset, run_dir.path / "minari", f"mimiclab/{motion}/behaviour-v0")
    return {
        "episodes": len(dataset.episodes),
        "transitions": dataset.num_transitions,
        "checkpoints_kept": len(dataset.sources),
        "checkpoints_measured": len(records),
        "dtw_cost": stats["dtw_cost"],
        "length": stats["length"],
        "detector": {k: term[k] for k in ("precision", "recall")},
        "dataset": path.name,
    }


def _split(dataset, fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Held-out whole episodes (at least one on each side where there are two)."""
    n = len(dataset.episodes)
    order = np.random.default_rng(seed).permutation(n)
    n_val = min(max(1, round(fraction * n)), n - 1) if n > 1 else 0
    return sorted(order[n_val:].tolist()), sorted(order[:n_val].tolist()) or sorted(order.tolist())


def run_dynamics(cfg: DynamicsConfig, ctx) -> dict[str, Any]:
    import torch

    from mimic.learn.checkpoint import load_checkpoint
    from mimic.learn.evaluate import write_eval_record
    from mimic.offline.dataset import load_dataset
    from mimic.offline.dynamics import Ensemble, EnsembleTrainer, fit_ensemble, replay_error
    from mimic.runs.context import JobStopped

    run_dir = ctx.run_dir
    run_dir.path.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    try:
        dataset = load_dataset(cfg.dataset)
    except (OSError, ValueError) as e:
        raise ConfigError("dataset", str(e)) from None
    train_idx, val_idx = _split(dataset, cfg.validation_fraction, cfg.seed)
    train, val = dataset.transitions(train_idx), dataset.transitions(val_idx)
    ensemble = Ensemble(train["obs"].shape[1], train["actions"].shape[1], cfg.hidden,
                        cfg.ensemble_size)  # fmt: skip
    ensemble.set_statistics(train["obs"], train["actions"], train["next_obs"])
    trainer = EnsembleTrainer(ensemble, cfg.lr, cfg.adam_eps, cfg.batch_size, cfg.seed)
    start = 0
    latest = run_dir.latest_checkpoint()
    if latest is not None:
        state = load_checkpoint(latest)
        ensemble.load_state_dict(state["networks"]["ensemble"])
        trainer.load_state(state["trainer"])
        start = int(state["epoch"]) + 1
        run_dir.truncate_metrics_after(start - 1)
        run_dir.resume_wall_time(float(state["wall_time"]))
    else:
        run_dir.truncate_metrics_after(-1)
    meta = {"env": dataset.env, "dataset": str(cfg.dataset)}

    def save(epoch: int):
        path = run_dir.checkpoint_path(epoch)
        ensemble.save(path, {**meta, "epoch": epoch, "trainer": trainer.state(),
                             "wall_time": run_dir.wall_time()})  # fmt: skip
        run_dir.mark_latest(path)
        return path

    def on_epoch(epoch: int, row: dict[str, float]) -> bool:
        run_dir.log_metrics(epoch, row)
        ctx.progress(epoch + 1, cfg.epochs, "epochs")
        if ctx.on_step:
            ctx.on_step(epoch, row)
        last = epoch + 1 == cfg.epochs
        if last or (epoch + 1) % cfg.checkpoint_every == 0:
            save(epoch)
        if ctx.should_stop() and not last:
            raise JobStopped(str(save(epoch)))
        return False

    ensemble.train()
    fit_ensemble(ensemble, trainer, train, val, range(start, cfg.epochs), on_epoch)
    ensemble.eval()
    replays = [(dataset.episodes[i].obs, dataset.episodes[i].actions)
               for i in val_idx[: cfg.replay_trajectories]]  # fmt: skip
    replay = replay_error(ensemble, replays, cfg.replay_steps)
    write_eval_record(run_dir, "replay", {"trajectories": len(replays), **replay})
    rows = run_dir.read_metrics()
    return {
        "epochs": cfg.epochs,
        "train_transitions": len(train["obs"]),
        "val_transitions": len(val["obs"]),
        "train_loss": rows[-1]["train_loss"] if rows else None,
        "val_loss": rows[-1]["val_loss"] if rows else None,
        "replay_relative_error_last": replay["relative"][-1] if replay["relative"] else None,
    }


def run_milo_job(cfg: MiloConfig, ctx) -> dict[str, Any]:
    from mimic.offline.milo import run_milo

    return run_milo(cfg, ctx.run_dir, ctx.should_stop, ctx.on_step)


def run_bc_job(cfg: BCStageConfig, ctx) -> dict[str, Any]:
    from mimic.offline.bc_baseline import run_bc

    return run_bc(cfg, ctx.run_dir, ctx.should_stop, ctx.on_step)
