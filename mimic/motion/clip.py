"""DeepMimic motion clips: `load_motion(path) -> Motion`.

File: a JSON object with "Loop" ("wrap" | "none") and "Frames", a list of rows of
1 + 43 numbers: the frame's duration (time to the next frame; ignored on the last frame),
then the pose vector (see mimic.characters.skeleton for its layout).

Semantics follow DeepMimic's loader: the first frame's root x, z are moved to the origin,
quaternions are normalised, rotations are slerped and positions/angles lerped between
bracketing frames. A wrap clip loops, adding per cycle the root displacement between its last
and first frame (y zeroed, heading not accumulated); an acyclic clip clamps to [0, duration].
Velocities are per-frame finite differences, linearly interpolated in time.
"""

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mimic import quat
from mimic.characters.skeleton import Skeleton, load_skeleton

LOOP_MODES = ("wrap", "none")
# Bounds a real clip is far inside (the shipped ones: frames of at most 1/16 s, at most 4.4 s
# in all); a clip past them is a mistake or an attack: its sampled series would be unbounded.
MAX_FRAME_DURATION = 10.0
MAX_DURATION = 600.0


class MotionFormatError(ValueError):
    """A clip file that is not a valid DeepMimic motion; the message names file, frame, field."""


@dataclass(frozen=True, eq=False)
class Motion:
    path: Path
    loop: str  # "wrap" (cyclic) or "none" (acyclic)
    frame_times: np.ndarray  # (N,) cumulative start times; frame_times[-1] == duration
    poses: np.ndarray  # (N, 43) after the origin shift and quaternion normalisation
    skeleton: Skeleton = field(repr=False)
    frame_velocities: np.ndarray = field(init=False, repr=False)  # (N, 43)
    _quat_index: np.ndarray = field(init=False, repr=False)  # (9, 4) pose indices of rotations

    def __post_init__(self) -> None:
        object.__setattr__(self, "frame_velocities", _frame_velocities(self))
        slots = np.array(_quat_slots(self.skeleton))
        object.__setattr__(self, "_quat_index", slots[:, None] + np.arange(4))

    @property
    def name(self) -> str:
        return self.path.stem.removeprefix(f"{self.skeleton.name}_")

    @property
    def num_frames(self) -> int:
        return len(self.frame_times)

    @property
    def duration(self) -> float:
        return float(self.frame_times[-1])

    @property
    def is_cyclic(self) -> bool:
        return self.loop == "wrap"

    @property
    def cycle_offset(self) -> np.ndarray:
        """Root translation added per completed cycle of a wrap clip (y zeroed)."""
        d = self.poses[-1, :3] - self.poses[0, :3]
        d[1] = 0.0
        return d

    def _locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Cycle count, bracketing frame index i, blend weight in [0, 1], and clip-local time."""
        t = np.asarray(t, dtype=float)
        if self.is_cyclic:
            cycles = np.floor(t / self.duration)
            local = t - cycles * self.duration
        else:
            cycles = np.zeros_like(t)
            local = np.clip(t, 0.0, self.duration)
        i = np.clip(
            np.searchsorted(self.frame_times, local, side="right") - 1, 0, self.num_frames - 2
        )
        dt = self.frame_times[i + 1] - self.frame_times[i]
        alpha = np.clip((local - self.frame_times[i]) / dt, 0.0, 1.0)
        return cycles, i, alpha, local

    def sample_pose(self, t: float | np.ndarray) -> np.ndarray:
        """Pose (43,) at time t seconds — or (..., 43) for an array of times."""
        cycles, i, alpha, _ = self._locate(t)
        p0, p1 = self.poses[i], self.poses[i + 1]
        a = np.asarray(alpha)[..., None]
        pose = (1.0 - a) * p0 + a * p1  # lerp: root position, revolute angles
        q = self._quat_index  # (9, 4): every rotation slerped in one call
        pose[..., q] = quat.slerp(p0[..., q], p1[..., q], a[..., None])
        pose[..., :3] += np.asarray(cycles)[..., None] * self.cycle_offset
        return pose

    def sample_velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity (43,) at time t: lerp of the bracketing frames' finite differences."""
        t_arr = np.asarray(t, dtype=float)
        _, i, alpha, _ = self._locate(t_arr)
        a = np.asarray(alpha)[..., None]
        vel = (1.0 - a) * self.frame_velocities[i] + a * self.frame_velocities[i + 1]
        if not self.is_cyclic:  # an acyclic clip holds still once it has ended
            vel = np.where((t_arr >= self.duration)[..., None], 0.0, vel)
        return vel

    def phase(self, t: float | np.ndarray) -> np.ndarray:
        """Fraction of the cycle in [0, 1) (acyclic: clamped time / duration)."""
        _, _, _, local = self._locate(t)
        return np.asarray(local) / self.duration


def _quat_slots(skeleton: Skeleton) -> list[int]:
    """Start index of every quaternion in the pose vector (root rotation included)."""
    slots = []
    for j in skeleton.joints:
        if j.type == "none":
            slots.append(j.pose_offset + 3)
        elif j.type == "spherical":
            slots.append(j.pose_offset)
    return slots


def _frame_velocities(m: Motion) -> np.ndarray:
    """Per-frame velocity: (frame f+1 − frame f) / duration f; the last frame copies its
    predecessor. Root angular velocity is world-frame (q1·q0⁻¹), joints local (q0⁻¹·q1)."""
    p0, p1 = m.poses[:-1], m.poses[1:]
    dt = np.diff(m.frame_times)[:, None]
    vel = np.zeros_like(m.poses)
    for j in m.skeleton.joints:
        o = j.pose_offset
        if j.type == "none":
            vel[:-1, o : o + 3] = (p1[:, o : o + 3] - p0[:, o : o + 3]) / dt
            dq = quat.multiply(p1[:, o + 3 : o + 7], quat.conjugate(p0[:, o + 3 : o + 7]))
            vel[:-1, o + 3 : o + 6] = quat.to_axis_angle(dq) / dt
        elif j.type == "spherical":
            dq = quat.multiply(quat.conjugate(p0[:, o : o + 4]), p1[:, o : o + 4])
            vel[:-1, o : o + 3] = quat.to_axis_angle(dq) / dt
        elif j.type == "revolute":
            vel[:-1, o] = (p1[:, o] - p0[:, o]) / dt[:, 0]
    vel[-1] = vel[-2]
    return vel


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _parse(path: Path, text: str, skeleton: Skeleton) -> Motion:
    def fail(msg: str) -> MotionFormatError:
        return MotionFormatError(f"{path}: {msg}")

    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise fail(f"not JSON ({e.msg} at line {e.lineno}, column {e.colno})") from None
    except RecursionError:
        raise fail("JSON nested too deeply (a clip is an object of lists of numbers)") from None
    if not isinstance(doc, dict):
        raise fail(f"expected a JSON object with 'Loop' and 'Frames', got {type(doc).__name__}")
    for key in ("Loop", "Frames"):
        if key not in doc:
            raise fail(f"missing key {key!r}")
    loop = doc["Loop"]
    if loop not in LOOP_MODES:
        raise fail(f"'Loop' must be one of {list(LOOP_MODES)}, got {loop!r}")
    frames = doc["Frames"]
    if not isinstance(frames, list):
        raise fail(f"'Frames' must be a list of frames, got {type(frames).__name__}")
    if len(frames) < 2:
        raise fail(f"'Frames' needs at least 2 frames, got {len(frames)}")

    width = skeleton.frame_size
    for f, row in enumerate(frames):
        if not isinstance(row, list) or len(row) != width:
            got = f"{len(row)} numbers" if isinstance(row, list) else type(row).__name__
            raise fail(f"frame {f}: expected {width} numbers, got {got}")
        for k, v in enumerate(row):
            if not _number(v):
                raise fail(f"frame {f}, value {k}: expected a number, got {v!r}")
            if not math.isfinite(v):
                raise fail(f"frame {f}, value {k}: non-finite number {v!r}")
    data = np.asarray(frames, dtype=float)

    durations = data[:-1, 0]  # the last frame's duration is ignored
    bad = np.flatnonzero(durations <= 0.0)
    if bad.size:
        f = int(bad[0])
        raise fail(f"frame {f}: duration must be positive, got {durations[f]!r}")
    bad = np.flatnonzero(durations > MAX_FRAME_DURATION)
    if bad.size:
        f = int(bad[0])
        raise fail(
            f"frame {f}: duration must be at most {MAX_FRAME_DURATION} s, got {durations[f]!r}"
        )
    total = float(durations.sum())
    if total > MAX_DURATION:
        raise fail(f"the frame durations add up to {total:.6g} s; at most {MAX_DURATION} s")

    poses = data[:, 1:].copy()
    for start in _quat_slots(skeleton):
        norms = np.linalg.norm(poses[:, start : start + 4], axis=1)
        zero = np.flatnonzero(norms < 1e-8)
        if zero.size:
            f = int(zero[0])
            raise fail(f"frame {f}, values {start + 1}-{start + 4}: zero-norm quaternion")
        poses[:, start : start + 4] /= norms[:, None]
    poses[:, [0, 2]] -= poses[0, [0, 2]]  # first frame's root x, z at the origin

    times = np.concatenate([[0.0], np.cumsum(durations)])
    return Motion(path=path, loop=loop, frame_times=times, poses=poses, skeleton=skeleton)


def load_motion(path: str | os.PathLike, skeleton: Skeleton | None = None) -> Motion:
    """Load and validate a clip. Any problem raises MotionFormatError, and nothing else."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise MotionFormatError(f"{path}: cannot read clip ({e})") from None
    return _parse(path, text, skeleton or load_skeleton("humanoid3d"))
