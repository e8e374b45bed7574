"""The character's kinematic state in the clip's y-up frame, from MuJoCo or from a clip.

`CharacterState` is the input of the observation, reward and AMP-feature functions in numpy.
The reference comes from forward kinematics of clip poses and velocities (`state_from_clip`),
the simulated character from MuJoCo (simulated.py, whose compiled per-step kernels do the same
math). Every field may carry leading batch dimensions.

Frames: MuJoCo's world is world_mj = C·world_clip (mimic.characters.character.C_MAT), so a
vector maps back as v_clip = Cᵀ·v_mj and a body rotation as R_clip = Cᵀ·R_mj; joint-local
quantities are the same in both. Heading (docs/deepmimic-reference.md §2): d = R_root·x̂,
heading = atan2(−d_z, d_x); H rotates about y by −heading, so H·d = x̂.
"""

import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from mimic.characters.skeleton import Skeleton
from mimic.envs import fk_kernel as fk


@dataclass(frozen=True)
class CharacterState:
    joint_pos: np.ndarray  # (..., J, 3) joint origins (world)
    body_pos: np.ndarray  # (..., J, 3) body centres (= body COM)
    body_rot: np.ndarray  # (..., J, 3, 3) body (= joint frame) world rotations
    body_vel: np.ndarray  # (..., J, 3) linear velocity of the body centres
    body_angvel: np.ndarray  # (..., J, 3) world angular velocities
    root_vel: np.ndarray  # (..., 3) linear velocity of the root joint origin
    revolute_angle: np.ndarray  # (..., R) knee/elbow angles in joint-id order
    revolute_rate: np.ndarray  # (..., R)
    com_pos: np.ndarray  # (..., 3) centre of mass of the whole character
    com_vel: np.ndarray  # (..., 3)
    local_rot: np.ndarray  # (..., J−1, 3, 3) R_parentᵀ·R_child of joints 1..J−1
    local_angvel: np.ndarray  # (..., J−1, 3) child-frame R_childᵀ·(ω_child − ω_parent)

    def take(self, index) -> "CharacterState":
        """The state(s) at `index` of the leading batch dimension."""
        return CharacterState(*(getattr(self, name)[index] for name in _FIELDS))

    def translated(self, offset: np.ndarray) -> "CharacterState":
        """The same state moved by `offset` (3,) in the world."""
        values = [getattr(self, name) for name in _FIELDS]
        values[0] = self.joint_pos + offset
        values[1] = self.body_pos + offset
        values[_FIELDS.index("com_pos")] = self.com_pos + offset
        return CharacterState(*values)

    @cached_property
    def heading_t(self) -> np.ndarray:
        """Hᵀ (..., 3, 3) of this state's heading: v @ heading_t = H·v for row vectors."""
        return np.swapaxes(heading_matrix(heading(self.root_rot)), -1, -2)

    @property
    def root_pos(self) -> np.ndarray:
        return self.joint_pos[..., 0, :]

    @property
    def root_rot(self) -> np.ndarray:
        return self.body_rot[..., 0, :, :]


_FIELDS = tuple(f.name for f in fields(CharacterState))


# -- heading -----------------------------------------------------------------------------


def heading(root_rot: np.ndarray) -> np.ndarray:
    """Heading angle(s) of root rotation matrices (..., 3, 3)."""
    if root_rot.ndim == 2:
        return math.atan2(-root_rot[2, 0], root_rot[0, 0])
    return np.arctan2(-root_rot[..., 2, 0], root_rot[..., 0, 0])


def heading_rotate(v: np.ndarray, h: np.ndarray) -> np.ndarray:
    """H·v: rotate vectors (..., 3) about y by −h; h broadcasts over the vector dims."""
    c, s = np.cos(h), np.sin(h)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([c * x - s * z, y, s * x + c * z], axis=-1)


def heading_matrix(h: np.ndarray) -> np.ndarray:
    """H as matrices (..., 3, 3); rotate row vectors with v @ Hᵀ."""
    if np.ndim(h) == 0:
        c, s = math.cos(h), math.sin(h)
        return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    c, s = np.cos(h), np.sin(h)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack(
        [
            np.stack([c, zero, -s], -1),
            np.stack([zero, one, zero], -1),
            np.stack([s, zero, c], -1),
        ],
        axis=-2,
    )


# -- joint-local quantities ----------------------------------------------------------------


def local_rotations(body_rot: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """R_parentᵀ·R_child (..., J−1, 3, 3) for joints 1..J−1."""
    return np.swapaxes(body_rot[..., parents, :, :], -1, -2) @ body_rot[..., 1:, :, :]


def local_angular_velocities(
    body_rot: np.ndarray, body_angvel: np.ndarray, parents: np.ndarray
) -> np.ndarray:
    """Child-frame joint angular velocity R_childᵀ·(ω_child − ω_parent), (..., J−1, 3)."""
    rel = body_angvel[..., 1:, :] - body_angvel[..., parents, :]
    return (rel[..., None, :] @ body_rot[..., 1:, :, :])[..., 0, :]


# -- from a clip pose and velocity --------------------------------------------------------


@dataclass(frozen=True)
class _TreeLayout:
    kind: np.ndarray  # fk_kernel joint kind codes
    parent: np.ndarray
    slot: np.ndarray  # first pose/velocity slot of each joint
    offsets: np.ndarray  # (J, 3) joint origin in the parent frame
    attach: np.ndarray  # (J, 3) body centre in the joint frame
    mass_fraction: np.ndarray
    revolute_slots: np.ndarray


_KINDS = {"none": fk.ROOT, "spherical": fk.SPHERICAL, "revolute": fk.REVOLUTE, "fixed": fk.FIXED}
_LAYOUTS: dict[str, _TreeLayout] = {}


def _tree_layout(skeleton: Skeleton) -> _TreeLayout:
    if skeleton.name not in _LAYOUTS:
        mass = np.array([b.mass for b in skeleton.bodies])
        _LAYOUTS[skeleton.name] = _TreeLayout(
            kind=np.array([_KINDS[j.type] for j in skeleton.joints], dtype=np.int64),
            parent=np.array([max(j.parent, 0) for j in skeleton.joints], dtype=np.int64),
            slot=np.array([j.pose_offset for j in skeleton.joints], dtype=np.int64),
            offsets=np.array([j.offset for j in skeleton.joints]),
            attach=np.array([b.attach for b in skeleton.bodies]),
            mass_fraction=mass / mass.sum(),
            revolute_slots=np.array(
                [j.pose_offset for j in skeleton.joints if j.type == "revolute"]
            ),
        )
    return _LAYOUTS[skeleton.name]


def state_from_clip(skeleton: Skeleton, pose: np.ndarray, vel: np.ndarray) -> CharacterState:
    """Forward kinematics of positions and velocities for poses/velocities (..., 43); the
    math is in fk_kernel.py."""
    lay = _tree_layout(skeleton)
    pose = np.asarray(pose, dtype=float)
    lead = pose.shape[:-1]
    p = np.ascontiguousarray(pose.reshape(-1, pose.shape[-1]))
    v = np.ascontiguousarray(np.asarray(vel, dtype=float).reshape(p.shape))
    n, nj = len(p), skeleton.num_joints
    out = {
        "joint_pos": np.empty((n, nj, 3)),
        "body_pos": np.empty((n, nj, 3)),
        "body_rot": np.empty((n, nj, 3, 3)),
        "body_vel": np.empty((n, nj, 3)),
        "body_angvel": np.empty((n, nj, 3)),
        "root_vel": np.empty((n, 3)),
        "local_rot": np.empty((n, nj - 1, 3, 3)),
        "local_angvel": np.empty((n, nj - 1, 3)),
        "com_pos": np.empty((n, 3)),
        "com_vel": np.empty((n, 3)),
    }
    fk.clip_forward_kinematics(
        p,
        v,
        lay.kind,
        lay.parent,
        lay.slot,
        lay.offsets,
        lay.attach,
        lay.mass_fraction,
        *out.values(),
    )
    out["revolute_angle"] = p[:, lay.revolute_slots]
    out["revolute_rate"] = v[:, lay.revolute_slots]
    return CharacterState(**{k: a.reshape(lead + a.shape[1:]) for k, a in out.items()})


def parent_indices(skeleton: Skeleton) -> np.ndarray:
    """Parent joint id of joints 1..J−1."""
    return np.array([j.parent for j in skeleton.joints[1:]], dtype=int)
