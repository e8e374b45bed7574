"""The `render` job: kinematic playback of a clip to an MP4 with a poster image."""

from pydantic import BaseModel, ConfigDict, Field, field_validator

from mimic.errors import ConfigError
from mimic.motion.library import motion_path, validated_motion_name
from mimic.references import MotionReference


class RenderConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    motion: MotionReference = Field(
        description="shipped clip name (walk, spinkick...) or a clip file path"
    )
    seconds: float = Field(5.0, gt=0, le=600, description="length of the video")
    width: int = Field(480, ge=16, le=1920, multiple_of=2)
    height: int = Field(480, ge=16, le=1080, multiple_of=2)
    fps: float = Field(30.0, gt=0, le=120)
    shadows: bool = False
    reflections: bool = False

    @field_validator("motion")
    @classmethod
    def _motion_exists(cls, value: str) -> str:
        return validated_motion_name(value)


def run(config: RenderConfig, ctx) -> dict:
    from mimic.motion import MotionFormatError, load_motion
    from mimic.render import RenderSettings, render_motion

    try:
        motion = load_motion(motion_path(config.motion))
    except (MotionFormatError, OSError) as e:  # a file that is there but is no clip
        raise ConfigError("motion", str(e)) from None
    settings = RenderSettings(
        width=config.width,
        height=config.height,
        shadows=config.shadows,
        reflections=config.reflections,
    )
    clip = ctx.run_dir.writable(ctx.run_dir.clip_file(motion.name))
    return render_motion(
        motion,
        clip,
        config.seconds,
        settings,
        fps=config.fps,
        poster=clip.with_suffix(".png"),
        progress=lambda done, total: ctx.progress(done, total, "frames"),
    )
