"""The 28-D action of DeepMimic/AMP and its mapping to the PD targets of MuJoCo's position
actuators (docs/deepmimic-reference.md §7).

Per actuated joint in joint-id order: spherical joints take an exponential map (3), revolute
joints an angle (1). Physical bounds are DeepMimic's: spherical components ±2π, revolute
μ ± 2·(high − low) around μ = (low + high)/2. The action space is the symmetric Box [−1, 1]
over those bounds, physical = μ + a·half_range (half_range 2π, or 2·(high − low)); zero action
= identity joint rotations, knees and elbows at mid-range. DeepMimic's own normalised units
(physical = a_spec·σ + μ, σ = π or 2·(high − low)) are a_spec = a·`spec_units`, i.e. 2 for
exp-map components and 1 for angles; its exploration std 0.05 is 0.05/`spec_units` here.

A spherical joint's exp-map v (norm clipped to 2π) is the rotation R = I + A·[v]× + B·[v]×²,
A = sin θ/θ, B = (1 − cos θ)/θ², θ = |v|, decomposed into the three hinge angles of
mimic.characters.euler (R = Rx(a)·Ry(b)·Rz(c)).
"""

import numpy as np
from gymnasium import spaces

from mimic.characters.skeleton import Skeleton
from mimic.envs.step_kernel import expmap_targets

TWO_PI = 2.0 * np.pi


class ActionMap:
    def __init__(self, skeleton: Skeleton):
        offsets, scales, low, high = [], [], [], []
        sph, rev = [], []
        k = 0
        for j in skeleton.joints:
            if j.type == "spherical":
                offsets += [0.0] * 3
                scales += [np.pi] * 3
                low += [-TWO_PI] * 3
                high += [TWO_PI] * 3
                sph.append(k)
                k += 3
            elif j.type == "revolute":
                lo, hi = j.lim_low[0], j.lim_high[0]
                mid, rng = 0.5 * (lo + hi), hi - lo
                offsets.append(mid)
                scales.append(2.0 * rng)
                low.append(mid - 2.0 * rng)
                high.append(mid + 2.0 * rng)
                rev.append(k)
                k += 1
        self.mean = np.array(offsets)  # μ
        self.std = np.array(scales)  # σ of DeepMimic's normalisation
        self.physical_low = np.array(low)
        self.physical_high = np.array(high)
        self.half_range = 0.5 * (self.physical_high - self.physical_low)
        self.spec_units = self.half_range / self.std
        self.size = k
        # spherical joints: (S, 3) index of their three components; revolute: (R,)
        self._sph = np.array(sph)[:, None] + np.arange(3)
        self._rev = np.array(rev)
        self.space = spaces.Box(low=-1.0, high=1.0, shape=(k,), dtype=np.float32)

    def to_physical(self, action: np.ndarray) -> np.ndarray:
        """Box action (clipped to [−1, 1]) -> exp-map components and angles (rad)."""
        a = np.minimum(np.maximum(np.asarray(action, dtype=float), -1.0), 1.0)
        return self.mean + a * self.half_range

    def write_targets(self, action: np.ndarray, ctrl: np.ndarray) -> None:
        """hinge_targets(action) written into ctrl, compiled (step_kernel.expmap_targets)."""
        expmap_targets(action, self.mean, self.half_range, self._sph[:, 0], self._rev, ctrl)

    def hinge_targets(self, action: np.ndarray) -> np.ndarray:
        """Normalised action (28,) -> position-actuator targets (28,) in actuator order
        (joint-id order, spherical x, y, z)."""
        phys = self.to_physical(action)
        targets = np.empty(self.size)
        targets[self._sph] = expmap_to_xyz(phys[self._sph])
        targets[self._rev] = phys[self._rev]
        return targets


def expmap_to_xyz(v: np.ndarray) -> np.ndarray:
    """Exponential maps (..., 3) -> hinge angles (a, b, c) with R = Rx(a)·Ry(b)·Rz(c)."""
    theta = np.sqrt(np.einsum("...i,...i->...", v, v))
    scale = np.minimum(1.0, TWO_PI / np.maximum(theta, 1e-12))  # |v| clipped to 2π
    v = v * scale[..., None]
    # A = sin θ/θ, B = (1 − cos θ)/θ² = 2·sin²(θ/2)/θ²; at θ -> 0 the floor keeps A = 1 and
    # B·K² vanishes (K = O(θ)), so no special case is needed.
    t = np.maximum(theta * scale, 1e-12)
    a = np.sin(t) / t
    b = 2.0 * (np.sin(0.5 * t) / t) ** 2
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    # R = I + A·K + B·K², K = [v]×; only the entries the decomposition needs.
    r00 = 1.0 - b * (y * y + z * z)
    r01 = b * x * y - a * z
    r02 = b * x * z + a * y
    r12 = b * y * z - a * x
    r22 = 1.0 - b * (x * x + y * y)
    out = np.empty(v.shape)
    out[..., 0] = np.arctan2(-r12, r22)
    out[..., 1] = np.arctan2(r02, np.sqrt(r00 * r00 + r01 * r01))
    out[..., 2] = np.arctan2(-r01, r00)
    return out
