"""Offscreen rendering with MuJoCo's own renderer, and H.264 MP4 encoding."""

from mimic.render.camera import RenderSettings, SceneRenderer
from mimic.render.playback import render_motion
from mimic.render.video import Mp4Writer

__all__ = ["Mp4Writer", "RenderSettings", "SceneRenderer", "render_motion"]
