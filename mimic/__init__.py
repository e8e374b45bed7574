"""MimicLab engine: motion clips, the DeepMimic humanoid in MuJoCo, environments, learners.

Importable without the service (no FastAPI, no Celery here).
"""

import ctypes.util
import os

__version__ = "0.1.0"


def _offscreen_gl() -> str:
    """MuJoCo picks its OpenGL backend when it is first imported: EGL where libEGL is
    installed, else OSMesa. No display is needed either way."""
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            return backend
    return "egl"  # rendering will fail with MuJoCo's own message naming the missing library


os.environ.setdefault("MUJOCO_GL", _offscreen_gl())
