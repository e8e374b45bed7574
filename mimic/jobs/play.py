"""The `play` job: a trained policy acting deterministically, rendered to an MP4 with a PNG
poster, the reference motion as a ghost on MimicLab's humanoids (what `mimic play` does).

Its source is a training run, a checkpoint or a shipped policy (`policy:NAME` at submit,
backend/references.py); the clip is clips/<name>.mp4 of the job's run directory.
"""

from pydantic import BaseModel, ConfigDict, Field, field_validator

from mimic.errors import ConfigError
from mimic.learn.config import MAX_SEED, existing_source
from mimic.references import PolicyReference


class PlayConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    source: PolicyReference = Field(
        max_length=4096,
        description="a shipped policy (policy:NAME), a training run directory or a checkpoint",
    )
    seconds: float = Field(10.0, gt=0, le=600, description="length of the video")
    width: int = Field(480, ge=16, le=1920, multiple_of=2)
    height: int = Field(480, ge=16, le=1080, multiple_of=2)
    seed: int = Field(12345, ge=0, le=MAX_SEED, description="seed of the first episode")
    ghost: bool = Field(True, description="draw the reference motion beside the character")
    name: str = Field("play", pattern=r"^[A-Za-z0-9_-]{1,64}$", description="clip name")

    _source_exists = field_validator("source")(existing_source)


def run(config: PlayConfig, ctx) -> dict:
    import torch

    from mimic.learn.checkpoint import CheckpointError
    from mimic.learn.evaluate import play_policy
    from mimic.learn.policy import load_policy

    torch.set_num_threads(1)
    try:
        cfg, policy, path = load_policy(config.source)
    except (CheckpointError, FileNotFoundError) as e:
        raise ConfigError("source", str(e)) from None
    ctx.progress(0, config.seconds, "s")
    record = play_policy(
        policy,
        cfg.env.id,
        cfg.env.kwargs.for_evaluation(),
        ctx.run_dir.writable(ctx.run_dir.clip_file(config.name)),
        config.seconds,
        config.seed,
        cfg.env.action_scaling,
        config.ghost,
        (config.width, config.height),
    )
    ctx.progress(record["seconds"], config.seconds, "s")
    return {**record, "source": str(path), "env_id": cfg.env.id}
