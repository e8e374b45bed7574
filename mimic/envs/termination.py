"""Termination rules (docs/deepmimic-reference.md §5): which bodies may not touch the ground,
runaway velocities, and the ground-penetration fix at reset. A contact counts when the geoms
touch (model.py).
"""

from collections.abc import Iterable

import mujoco
import numpy as np

from mimic.characters.skeleton import Skeleton

LIFT_CLEARANCE = 0.001  # m above the deepest penetration after a reset
VELOCITY_LIMIT = 100.0  # m/s or rad/s in any component of any body -> invalid episode

# Per-clip fall bodies of DeepMimic's args files; every other clip: all bodies but the feet.
CLIP_FALL_BODIES = {
    "cartwheel": (
        "root",
        "chest",
        "neck",
        "right_hip",
        "right_knee",
        "right_shoulder",
        "right_elbow",
        "left_hip",
        "left_knee",
        "left_shoulder",
        "left_elbow",
    ),  # fmt: skip
    "crawl": ("root", "chest", "neck"),
    "roll": (),
    "getup_facedown": (),
    "getup_faceup": (),
}
FEET = ("right_ankle", "left_ankle")


def default_fall_bodies(skeleton: Skeleton, motion_name: str) -> tuple[str, ...]:
    if motion_name in CLIP_FALL_BODIES:
        return CLIP_FALL_BODIES[motion_name]
    return tuple(j.name for j in skeleton.joints if j.name not in FEET)


def resolve_fall_bodies(skeleton: Skeleton, bodies: Iterable[str | int]) -> tuple[int, ...]:
    """Joint ids of bodies given by name or id."""
    names = [j.name for j in skeleton.joints]
    out = []
    for b in bodies:
        if isinstance(b, str):
            if b not in names:
                raise ValueError(f"unknown fall body {b!r}; bodies: {', '.join(names)}")
            out.append(names.index(b))
        elif isinstance(b, int | np.integer) and not isinstance(b, bool) and 0 <= b < len(names):
            out.append(int(b))
        else:
            raise ValueError(
                f"fall body must be a body name or an id in 0..{len(names) - 1}, got {b!r}"
            )
    return tuple(sorted(set(out)))


class GroundClearance:
    """Lowest world z of a set of sphere, capsule and box geoms (kinematics current).

    A geom's lowest point lies Σ_k |R_zk|·e_k + r below its centre, with R_zk the world z of
    its local axis k: sphere e = 0, r = radius; capsule e = (0, 0, half length), r = radius;
    box e = half sizes, r = 0.
    """

    def __init__(self, model: mujoco.MjModel, geoms: np.ndarray):
        self.geoms = np.asarray(geoms)
        kind, size = model.geom_type[self.geoms], model.geom_size[self.geoms]
        self.extent = np.zeros((len(self.geoms), 3))
        self.radius = np.zeros(len(self.geoms))
        for i, (k, sz) in enumerate(zip(kind, size, strict=True)):
            if k == mujoco.mjtGeom.mjGEOM_SPHERE:
                self.radius[i] = sz[0]
            elif k == mujoco.mjtGeom.mjGEOM_CAPSULE:
                self.extent[i, 2], self.radius[i] = sz[1], sz[0]
            elif k == mujoco.mjtGeom.mjGEOM_BOX:
                self.extent[i] = sz
            else:
                raise ValueError(f"geom {int(self.geoms[i])}: only spheres, capsules and boxes")

    def lowest(self, data: mujoco.MjData) -> float:
        g = self.geoms
        rz = np.abs(data.geom_xmat[g, 6:9])  # row z of each rotation: world z of local axes
        below = np.einsum("gk,gk->g", rz, self.extent) + self.radius
        return float(np.min(data.geom_xpos[g, 2] - below))
