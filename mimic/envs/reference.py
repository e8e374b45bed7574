"""The reference (kinematic) character along an episode.

Control step k of an episode that started at reference time t0 looks at the clip at
t_k = t0 + k·dt, turned by the episode's origin heading. States are computed by clip forward
kinematics in batches of CHUNK steps, so the per-step cost is a lookup.
"""

import numpy as np

from mimic.envs.character_state import CharacterState, state_from_clip
from mimic.envs.reset_options import heading_rotation
from mimic.motion import Motion

CHUNK = 32


class ReferenceTrack:
    def __init__(self, motion: Motion, dt: float, t0: float, heading_angle: float = 0.0):
        self.motion = motion
        self.dt = dt
        self.t0 = t0
        self.heading_angle = heading_angle
        self._chunks: dict[int, tuple[np.ndarray, np.ndarray, CharacterState]] = {}

    def time(self, k: int) -> float:
        return self.t0 + k * self.dt

    def _chunk(self, k: int) -> tuple[tuple[np.ndarray, np.ndarray, CharacterState], int]:
        c = (k + 1) // CHUNK  # step −1 (the one before the start) lies in chunk 0
        if c not in self._chunks:
            steps = np.arange(c * CHUNK - 1, (c + 1) * CHUNK - 1)
            t = self.t0 + steps * self.dt
            pose, vel = self.motion.sample_pose(t), self.motion.sample_velocity(t)
            if self.heading_angle:
                pose, vel = heading_rotation(pose, vel, self.heading_angle)
            self._chunks = {key: v for key, v in self._chunks.items() if key >= c - 1}
            self._chunks[c] = (pose, vel, state_from_clip(self.motion.skeleton, pose, vel))
        return self._chunks[c], (k + 1) % CHUNK

    def pose_velocity(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        (pose, vel, _), i = self._chunk(k)
        return pose[i], vel[i]

    def state(self, k: int) -> CharacterState:
        (_, _, state), i = self._chunk(k)
        return state.take(i)

    def cycle(self, k: int) -> int:
        """Completed cycles of a wrap clip at step k (0 for acyclic clips)."""
        if not self.motion.is_cyclic:
            return 0
        return int(np.floor(self.time(k) / self.motion.duration))
