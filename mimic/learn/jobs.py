"""Run functions of the `train` and `evaluate` job kinds (mimic/jobs/runner.py protocol)."""

from collections.abc import Callable
from typing import Any

from mimic.jobs.runner import JobContext, JobStopped
from mimic.learn.config import EvaluateConfig, TrainConfig


def run_train(
    config: TrainConfig,
    ctx: JobContext,
    on_iteration: Callable[[int, dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    from mimic.learn.train import TrainingStopped, train

    try:
        return train(config, ctx.run_dir, should_stop=ctx.should_stop, on_iteration=on_iteration)
    except TrainingStopped as e:
        raise JobStopped(str(e)) from None


def run_evaluate(config: EvaluateConfig, ctx: JobContext) -> dict[str, Any]:
    import torch

    from mimic.learn.evaluate import evaluate_policy, write_eval_record
    from mimic.learn.policy import load_policy

    torch.set_num_threads(1)
    cfg, policy, path = load_policy(config.source)
    video = ctx.run_dir.clips / f"{config.name}.mp4" if config.video else None
    ctx.progress(0, config.episodes, "episodes")
    record = evaluate_policy(
        policy,
        cfg.env.id,
        cfg.env.kwargs,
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
