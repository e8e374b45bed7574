"""Frames of an env: the simulated character offscreen, optionally with the reference drawn as
a translucent ghost beside it; or MuJoCo's interactive viewer."""

import mujoco
import numpy as np

from mimic.render import RenderSettings

GHOST_RGBA = (0.95, 0.6, 0.25, 0.35)  # translucent orange
# The default camera looks at the character's left side (azimuth 90°, along MuJoCo −y), so the
# ghost stands 1 m along −x to be seen beside the character, not behind it.
GHOST_OFFSET = (-1.0, 0.0, 0.0)


class EnvRenderer:
    def __init__(self, model: mujoco.MjModel, settings: RenderSettings, track_body: int):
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
        self._ghost = mujoco.MjData(model)

    def render(self, data: mujoco.MjData, ghost_qpos: np.ndarray | None = None) -> np.ndarray:
        lookat = data.xpos[self.track_body].copy()
        lookat[2] = max(lookat[2], 0.8)  # keep the horizon steady when the character falls
        self._camera.lookat[:] = lookat
        self._renderer.update_scene(data, camera=self._camera, scene_option=self._option)
        if ghost_qpos is not None:
            self._ghost.qpos[:] = ghost_qpos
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
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()


class HumanViewer:
    """MuJoCo's passive viewer window; needs a display."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        import mujoco.viewer

        self._viewer = mujoco.viewer.launch_passive(model, data)

    def sync(self) -> None:
        self._viewer.sync()

    def close(self) -> None:
        self._viewer.close()
