"""A MuJoCo offscreen renderer with a camera that follows the character's root, optionally
drawing a second pose of the same model (the reference) as a translucent ghost."""

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class RenderSettings:
    width: int = 480
    height: int = 480
    # Shadows and reflections cost ~4x on a CPU rasteriser (~12 vs ~50 frames/s at 480x480).
    shadows: bool = False
    reflections: bool = False
    distance: float = 4.0  # camera distance from the root (m)
    azimuth: float = 90.0  # degrees; 90 looks at the character's left side (it faces +x)
    elevation: float = -12.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if v < 16 or v > 4096 or v % 2:
                raise ValueError(f"{name} must be an even number of pixels in 16..4096, got {v}")


GHOST_RGBA = (0.95, 0.6, 0.25, 0.35)  # translucent orange
# The default camera looks at the character's left side (azimuth 90°, along MuJoCo −y), so the
# ghost stands 1 m along −x to be seen beside the character, not behind it.
GHOST_OFFSET = (-1.0, 0.0, 0.0)


class SceneRenderer:
    """Renders RGB frames of a model's state, tracking a body (the root by default)."""

    def __init__(self, model: mujoco.MjModel, settings: RenderSettings, track_body: int = 1):
        self.model = model
        self.settings = settings
        self.track_body = track_body
        self._renderer = mujoco.Renderer(model, height=settings.height, width=settings.width)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.distance = settings.distance
        self._camera.azimuth = settings.azimuth
        self._camera.elevation = settings.elevation
        scene = self._renderer.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = settings.shadows
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = settings.reflections
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._ghost: mujoco.MjData | None = None

    def render(self, data: mujoco.MjData, ghost_qpos: np.ndarray | None = None) -> np.ndarray:
        """(height, width, 3) uint8 frame of `data` (kinematics must be current), with the
        pose `ghost_qpos` drawn beside it as a ghost when given."""
        lookat = data.xpos[self.track_body].copy()
        lookat[2] = max(lookat[2], 0.8)  # keep the horizon steady when the character falls
        self._camera.lookat[:] = lookat
        self._renderer.update_scene(data, camera=self._camera, scene_option=self._option)
        if ghost_qpos is not None:
            self._add_ghost(ghost_qpos)
        return self._renderer.render()

    def _add_ghost(self, qpos: np.ndarray) -> None:
        if self._ghost is None:
            self._ghost = mujoco.MjData(self.model)
        self._ghost.qpos[:] = qpos
        self._ghost.qpos[:3] += GHOST_OFFSET  # the root's free joint position
        mujoco.mj_kinematics(self.model, self._ghost)
        scene = self._renderer.scene
        first = scene.ngeom
        mujoco.mjv_addGeoms(
            self.model,
            self._ghost,
            self._option,
            self._perturb,
            mujoco.mjtCatBit.mjCAT_DYNAMIC,
            scene,
        )
        for g in range(first, scene.ngeom):
            scene.geoms[g].rgba[:] = GHOST_RGBA

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> "SceneRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
