"""MuJoCo's interactive viewer for render_mode="human" (offscreen frames, with the reference
as a ghost, come from mimic.render.SceneRenderer)."""

import mujoco


class HumanViewer:
    """MuJoCo's passive viewer window; needs a display."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        import mujoco.viewer

        self._viewer = mujoco.viewer.launch_passive(model, data)

    def sync(self) -> None:
        self._viewer.sync()

    def close(self) -> None:
        self._viewer.close()
