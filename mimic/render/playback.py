"""Kinematic playback of a motion clip on the character, rendered to MP4."""

import os
from collections.abc import Callable
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from mimic.characters import Character, load_character
from mimic.motion import Motion
from mimic.render.camera import RenderSettings, SceneRenderer
from mimic.render.video import Mp4Writer


def render_motion(
    motion: Motion,
    out: str | os.PathLike,
    seconds: float | None = None,
    settings: RenderSettings | None = None,
    fps: float = 30.0,
    character: Character | None = None,
    progress: Callable[[int, int], None] | None = None,
    poster: str | os.PathLike | None = None,
) -> dict:
    """Pose the character along the clip at `fps` for `seconds` (default: one clip length)
    and write an MP4, and optionally its middle frame as a PNG poster. `progress(done,
    total)` is called after every frame."""
    seconds = motion.duration if seconds is None else float(seconds)
    if not np.isfinite(seconds) or seconds <= 0:
        raise ValueError(f"seconds must be a positive number, got {seconds}")
    settings = settings or RenderSettings()
    character = character or load_character(motion.skeleton.name)
    model = character.model
    data = mujoco.MjData(model)
    n = max(1, int(round(seconds * fps)))
    times = np.arange(n) / fps
    qpos = character.pose_to_qpos(motion.sample_pose(times))
    out = Path(out)
    with (
        SceneRenderer(model, settings) as renderer,
        Mp4Writer(out, settings.width, settings.height, fps) as video,
    ):
        for k in range(n):
            data.qpos[:] = qpos[k]
            mujoco.mj_kinematics(model, data)
            frame = renderer.render(data)
            video.write(frame)
            if poster is not None and k == n // 2:
                imageio.imwrite(poster, frame)
            if progress:
                progress(k + 1, n)
    return {
        "path": str(out),
        "poster": str(poster) if poster is not None else None,
        "frames": n,
        "fps": fps,
        "seconds": n / fps,
        "width": settings.width,
        "height": settings.height,
        "bytes": out.stat().st_size,
    }
