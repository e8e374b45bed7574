"""The reference (kinematic) character along an episode.

Control step k of an episode that started at reference time t0 looks at the clip at
t_k = t0 + k·dt, turned by the episode's origin heading. Its states, and rows of the numbers
the imitation reward compares (step_kernel.reference_rows), come from clip forward kinematics
in batches of steps whose size doubles from FIRST_CHUNK to MAX_CHUNK: a batch costs about the
same for 32 steps as for 64, and most early training episodes end within the first.
"""

import math

import numpy as np

from mimic.envs.character_state import CharacterState, state_from_clip
from mimic.envs.reset_options import heading_rotation
from mimic.envs.reward import end_effector_features
from mimic.envs.step_kernel import reference_rows
from mimic.motion import Motion

FIRST_CHUNK = 32
MAX_CHUNK = 64


class ReferenceTrack:
    def __init__(self, motion: Motion, dt: float, t0: float, heading_angle: float = 0.0):
        self.motion = motion
        self._end_effectors = np.array(motion.skeleton.end_effectors)
        self.dt = dt
        self.t0 = t0
        self.heading_angle = heading_angle
        self._start, self._end, self._size = 0, 0, FIRST_CHUNK // 2
        self._compute(-1)  # the step before the start (the AMP features' previous state)

    def time(self, k: int) -> float:
        return self.t0 + k * self.dt

    def _compute(self, start: int) -> None:
        self._size = min(2 * self._size, MAX_CHUNK)
        steps = np.arange(start, start + self._size)
        t = self.t0 + steps * self.dt
        pose, vel = self.motion.sample_pose(t), self.motion.sample_velocity(t)
        if self.heading_angle:
            pose, vel = heading_rotation(pose, vel, self.heading_angle)
        self._pose, self._vel = pose, vel
        self._states = state_from_clip(self.motion.skeleton, pose, vel)
        ee = end_effector_features(self._states, self._end_effectors)
        self._rows = reference_rows(self._states, ee)
        self._start, self._end = start, start + self._size

    def _index(self, k: int) -> int:
        if not self._start <= k < self._end:
            self._compute(k if k < self._start or k > self._end else self._end)
        return k - self._start

    def pose_velocity(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        i = self._index(k)
        return self._pose[i], self._vel[i]

    # Each reader takes the index first: _index may replace the chunk, and an expression
    # such as self._rows[self._index(k)] would read the attribute before that, from the old one.

    def state(self, k: int) -> CharacterState:
        i = self._index(k)
        return self._states.take(i)

    def row(self, k: int) -> np.ndarray:
        """Step k's numbers in step_kernel's reference-row layout."""
        i = self._index(k)
        return self._rows[i]

    def cycle(self, k: int) -> int:
        """Completed cycles of a wrap clip at step k (0 for acyclic clips)."""
        if not self.motion.is_cyclic:
            return 0
        return math.floor(self.time(k) / self.motion.duration)

    def phase(self, k: int) -> float:
        """Fraction of the cycle (acyclic: of the clip, clamped) at step k."""
        t, length = self.time(k), self.motion.duration
        if self.motion.is_cyclic:
            return (t - math.floor(t / length) * length) / length
        return min(max(t, 0.0), length) / length
