"""Reset options: which reference time to start from and how to perturb the initial state.

Defaults reproduce DeepMimic's reference state initialisation (RSI): a random time, the
simulated character a copy of the reference pose and velocity. The noise modes are those
MimicLab's predecessor added (docs/deepmimic-reference.md §5): random rotations U(−θ, θ) on
every joint but hips and ankles (knees only when asked), additive U(−ε, ε) noise on the whole
pose and velocity vector, the velocity scaled between zero and the reference (α), and a random
heading of the reference origin. Failure-weighted starts (BeyondMimic's adaptive sampling,
weights from mimic/learn/start_weights.py): `start_weights` splits the clip into equal bins
and draws the start's bin by those weights, then the time uniformly within the bin.
"""

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from mimic import quat
from mimic.characters.skeleton import Skeleton

_Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class ResetOptions:
    time: float | None = None  # reference time (s); None with no frame_index: RSI
    frame_index: int | None = None  # start at this clip frame
    random_rotation: bool = False
    rotation_range_deg: float = 40.0
    knee_rotation: bool = False
    state_noise: float = 0.0  # ε
    velocity_scale: float = 1.0  # α: initial velocity = α·reference velocity
    random_heading: bool = False
    # per equal bin of the clip, for a random start (no time or frame_index); None: U[0, T]
    start_weights: tuple[float, ...] | None = None

    def merged(self, options: Mapping | None) -> "ResetOptions":
        """These options overridden by `options`, validated; unknown keys are errors."""
        if not options:
            return self
        known = {f.name for f in fields(self)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {', '.join(map(repr, unknown))}; "
                f"known: {', '.join(sorted(known))}"
            )
        options = dict(options)
        if options.get("start_weights") is not None:
            options["start_weights"] = _weights(options["start_weights"])
        out = replace(self, **options)
        out.validate()
        return out

    def validate(self) -> None:
        if self.time is not None and self.frame_index is not None:
            raise ValueError("reset options 'time' and 'frame_index' exclude each other")
        if self.time is not None and not np.isfinite(self.time):
            raise ValueError(f"reset option 'time' must be a finite number, got {self.time!r}")
        if self.frame_index is not None and (
            isinstance(self.frame_index, bool) or not isinstance(self.frame_index, int | np.integer)
        ):
            raise ValueError(f"reset option 'frame_index' must be an int, got {self.frame_index!r}")
        for name in ("rotation_range_deg", "state_noise", "velocity_scale"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
                raise ValueError(f"reset option {name!r} must be a number >= 0, got {v!r}")
        for name in ("random_rotation", "knee_rotation", "random_heading"):
            if not isinstance(getattr(self, name), bool | np.bool_):
                raise ValueError(f"reset option {name!r} must be True or False")

    @property
    def start_bins(self) -> int:
        """Bins of the weighted start (0: none)."""
        return 0 if self.start_weights is None else len(self.start_weights)

    @classmethod
    def from_mapping(cls, options: Mapping | None) -> "ResetOptions":
        return cls().merged(options)


def start_time(opts: ResetOptions, frame_times: np.ndarray, rng: np.random.Generator) -> float:
    if opts.frame_index is not None:
        n = len(frame_times)
        if not 0 <= opts.frame_index < n:
            raise ValueError(
                f"reset option 'frame_index' must be in 0..{n - 1}, got {opts.frame_index}"
            )
        return float(frame_times[opts.frame_index])
    if opts.time is not None:
        return float(opts.time)
    if opts.start_weights is not None:
        w = np.asarray(opts.start_weights)
        b = int(rng.choice(len(w), p=w / w.sum()))
        width = frame_times[-1] / len(w)
        return float(rng.uniform(b * width, (b + 1) * width))
    return float(rng.uniform(0.0, frame_times[-1]))


def _weights(value) -> tuple[float, ...]:
    """start_weights as a tuple of floats: at least one, each finite and >= 0, not all 0."""
    try:
        w = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        w = None
    if w is None or w.ndim != 1 or w.size == 0 or not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(
            f"reset option 'start_weights' must be a list of numbers >= 0 (one per bin of the "
            f"clip), got {value!r}"
        )
    if w.sum() <= 0:
        raise ValueError("reset option 'start_weights' must not be all zero")
    return tuple(w.tolist())


def start_bin(t0: float, duration: float, bins: int) -> int:
    """The bin of [0, duration) in `bins` equal pieces that start time t0 falls in (a time past
    a cyclic clip's end: its place in the cycle)."""
    local = t0 - np.floor(t0 / duration) * duration if t0 > duration else max(t0, 0.0)
    return min(bins - 1, int(local / duration * bins))


def heading_rotation(pose: np.ndarray, vel: np.ndarray, angle: float) -> tuple:
    """Pose and velocity (..., 43) turned by `angle` about the world y axis (origin)."""
    q = quat.about_axis(_Y, angle)
    r = quat.to_matrix(q)
    pose, vel = pose.copy(), vel.copy()
    pose[..., 0:3] = pose[..., 0:3] @ r.T
    pose[..., 3:7] = quat.multiply(q, pose[..., 3:7])
    vel[..., 0:3] = vel[..., 0:3] @ r.T
    vel[..., 3:6] = vel[..., 3:6] @ r.T
    return pose, vel


def perturb(
    opts: ResetOptions,
    skeleton: Skeleton,
    pose: np.ndarray,
    vel: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """The simulated character's initial pose and velocity (43,) from the reference's."""
    pose, vel = pose.copy(), vel * opts.velocity_scale
    if opts.random_rotation:
        theta = np.deg2rad(opts.rotation_range_deg)
        for j in skeleton.joints:
            if "hip" in j.name or "ankle" in j.name:  # keeps a standing start standing
                continue
            o = j.pose_offset
            if j.type == "spherical":
                axis = rng.normal(size=3)
                axis /= np.linalg.norm(axis)
                dq = quat.about_axis(axis, rng.uniform(-theta, theta))
                pose[o : o + 4] = quat.multiply(pose[o : o + 4], dq)
            elif j.type == "revolute" and ("knee" not in j.name or opts.knee_rotation):
                lo, hi = j.lim_low[0], j.lim_high[0]
                pose[o] = np.clip(pose[o] + rng.uniform(-theta, theta), lo, hi)
    if opts.state_noise > 0:
        eps = opts.state_noise
        pose = pose + rng.uniform(-eps, eps, size=pose.shape)
        vel = vel + rng.uniform(-eps, eps, size=vel.shape)
        for j in skeleton.joints:  # quaternions back onto the unit sphere, pads kept zero
            if j.type == "none":
                q, pad = j.pose_offset + 3, j.pose_offset + 6
            elif j.type == "spherical":
                q, pad = j.pose_offset, j.pose_offset + 3
            else:
                continue
            pose[q : q + 4] = quat.normalize(pose[q : q + 4])
            vel[pad] = 0.0
    return pose, vel
