"""Termination rules (spec §6): ground contact of a fall body, runaway velocities, and the
ground-penetration fix at reset.

A contact counts when its distance is within 1 mm (DeepMimic's ContactManager). The ground
geom gets margin = gap = 1 mm: MuJoCo then reports pairs closer than 1 mm but only those that
actually penetrate enter the solver, so the physics is unchanged.
"""

from collections.abc import Iterable

import mujoco
import numpy as np

from mimic.characters.skeleton import Skeleton

CONTACT_DISTANCE = 0.001  # m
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


def prepare_contacts(model: mujoco.MjModel, ground_geom: int) -> None:
    model.geom_margin[ground_geom] = CONTACT_DISTANCE
    model.geom_gap[ground_geom] = CONTACT_DISTANCE


class FallContacts:
    """Is any listed body within CONTACT_DISTANCE of the ground in the current contact list?"""

    def __init__(self, model: mujoco.MjModel, ground_geom: int, fall_body_ids: Iterable[int]):
        fall = np.zeros(model.ngeom, dtype=bool)
        fall_bodies = set(int(b) for b in fall_body_ids)
        fall[[g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in fall_bodies]] = True
        self._pair = np.zeros((model.ngeom, model.ngeom), dtype=bool)
        self._pair[ground_geom, fall] = True
        self._pair[fall, ground_geom] = True
        self.enabled = bool(fall.any())

    def touching(self, data: mujoco.MjData) -> bool:
        n = data.ncon
        if not n or not self.enabled:
            return False
        g = data.contact.geom[:n]
        return bool(self._pair[g[:, 0], g[:, 1]].any())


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
