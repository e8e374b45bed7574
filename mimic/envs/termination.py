"""Termination rules (spec §6): which bodies may not touch the ground, runaway velocities,
and the ground-penetration fix at reset. A contact counts when the geoms touch (model.py).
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


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray) -> float:
    """Lowest world z of the given sphere, capsule and box geoms (kinematics current)."""
    z = data.geom_xpos[geoms, 2]
    rz = data.geom_xmat[geoms].reshape(-1, 3, 3)[:, 2, :]  # world z of each local axis
    size = model.geom_size[geoms]
    kind = model.geom_type[geoms]
    sphere = z - size[:, 0]
    capsule = z - np.abs(rz[:, 2]) * size[:, 1] - size[:, 0]
    box = z - np.sum(np.abs(rz) * size, axis=1)
    low = np.where(
        kind == mujoco.mjtGeom.mjGEOM_SPHERE,
        sphere,
        np.where(kind == mujoco.mjtGeom.mjGEOM_CAPSULE, capsule, box),
    )
    known = (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_BOX)
    if not np.isin(kind, known).all():
        raise ValueError("lowest_point handles sphere, capsule and box geoms only")
    return float(low.min())
