"""Run functions of the `train` and `evaluate` job kinds (mimic/jobs/context.py protocol)."""

from typing import Any

from mimic.errors import ConfigError
from mimic.learn.config import EvaluateConfig, TrainConfig
from mimic.runs.context import JobContext, JobStopped


def run_train(config: TrainConfig, ctx: JobContext) -> dict[str, Any]:
    from mimic.learn.train import TrainingStopped, train

    try:
        return train(config, ctx.run_dir, should_stop=ctx.should_stop, on_iteration=ctx.on_step)
    except TrainingStopped as e:
        raise JobStopped(str(e)) from None


def run_evaluate(config: EvaluateConfig, ctx: JobContext) -> dict[str, Any]:
    import torch

    from mimic.learn.checkpoint import CheckpointError
    from mimic.learn.evaluate import evaluate_policy, write_eval_record
    from mimic.learn.policy import load_policy

    torch.set_num_threads(1)
    try:
        cfg, policy, path = load_policy(config.source)
    except (CheckpointError, FileNotFoundError) as e:
        raise ConfigError("source", str(e)) from None
    video = ctx.run_dir.writable(ctx.run_dir.clip_file(config.name)) if config.video else None
    ctx.progress(0, config.episodes, "episodes")
    record = evaluate_policy(
        policy,
        cfg.env.id,
        cfg.env.kwargs.for_evaluation(),
        config.episodes,
        config.seed,
        video,
        config.video_seconds,
        cfg.env.action_scaling,
    )
    record["checkpoint"] = str(path)
    write_eval_record(ctx.run_dir, config.name, record)
    ctx.progress(config.episodes, config.episodes, "episodes")
    return {k: v for k, v in record.items() if k != "episodes"}
