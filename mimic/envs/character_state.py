"""The character's kinematic state in the clip's y-up frame, from MuJoCo or from a clip.

`CharacterState` is the one input of the observation, reward and AMP-feature functions, so the
simulated character (read from MuJoCo, `state_from_mujoco`) and the reference (forward
kinematics of a clip pose and velocity in numpy, `state_from_clip`) go through the same math.
Every field may carry leading batch dimensions.

Frames: MuJoCo's world is world_mj = C·world_clip (mimic.characters.character.C_MAT), so a
vector maps back as v_clip = Cᵀ·v_mj and a body rotation as R_clip = Cᵀ·R_mj; joint-local
quantities are the same in both. Heading (spec §2): d = R_root·x̂, heading = atan2(−d_z, d_x);
H rotates about y by −heading, so H·d = x̂.
"""

import math
from dataclasses import dataclass, fields
from functools import cached_property

import mujoco
import numpy as np

from mimic import quat
from mimic.characters.character import C_MAT, Character
from mimic.characters.skeleton import Skeleton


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


# -- from MuJoCo ---------------------------------------------------------------------------


class MujocoStateReader:
    """Reads a CharacterState from MjData whose kinematics, COM positions and velocity sensors
    are current (mj_kinematics, mj_comPos, mj_comVel, mj_sensorVel, or mj_forward).

    The model carries framelinvel/frameangvel sensors of every body's centre in joint order
    at `sensor_adr` (mimic.envs.model), so body velocities come from MuJoCo in one read.
    """

    def __init__(self, character: Character, sensor_adr: int):
        m = character.model
        sk = character.skeleton
        self.parents = parent_indices(sk)
        self.body_ids = np.asarray(character.body_ids)
        self.root_body = int(self.body_ids[0])
        free = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, sk.joints[0].name)
        self.root_dof = int(m.jnt_dofadr[free])
        rev = [j for j in sk.joints if j.type == "revolute"]
        jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in rev]
        self.revolute_qpos = np.array([m.jnt_qposadr[i] for i in jids], dtype=int)
        self.revolute_dof = np.array([m.jnt_dofadr[i] for i in jids], dtype=int)
        mass = m.body_mass[self.body_ids]
        self.mass_fraction = mass / mass.sum()
        self.n = len(self.body_ids)
        self.sensors = slice(sensor_adr, sensor_adr + 6 * self.n)

    def read(self, data: mujoco.MjData) -> CharacterState:
        b, n = self.body_ids, self.n
        r = self.root_dof
        # Every world vector in one (4n + 2, 3) block, mapped to the clip frame at once.
        vecs = (
            np.concatenate(
                [
                    data.xpos[b],
                    data.xipos[b],
                    data.sensordata[self.sensors].reshape(2 * n, 3),  # linvel, angvel
                    data.subtree_com[self.root_body : self.root_body + 1],
                    data.qvel[None, r : r + 3],
                ]
            )
            @ C_MAT
        )
        body_rot = C_MAT.T @ data.xmat[b].reshape(n, 3, 3)
        body_vel, body_angvel = vecs[2 * n : 3 * n], vecs[3 * n : 4 * n]
        return CharacterState(
            joint_pos=vecs[:n],
            body_pos=vecs[n : 2 * n],
            body_rot=body_rot,
            body_vel=body_vel,
            body_angvel=body_angvel,
            root_vel=vecs[4 * n + 1],
            revolute_angle=data.qpos[self.revolute_qpos],
            revolute_rate=data.qvel[self.revolute_dof],
            com_pos=vecs[4 * n],
            com_vel=self.mass_fraction @ body_vel,
            local_rot=local_rotations(body_rot, self.parents),
            local_angvel=local_angular_velocities(body_rot, body_angvel, self.parents),
        )


# -- from a clip pose and velocity (numpy only) ----------------------------------------------

_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis (np.cross costs several times more on small arrays)."""
    return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]


@dataclass(frozen=True)
class _TreeLayout:
    levels: tuple[tuple[np.ndarray, np.ndarray], ...]  # (joint ids, their parents) by depth
    sph_ids: np.ndarray
    sph_pose: np.ndarray  # (S, 4) quaternion slots
    sph_vel: np.ndarray  # (S, 3) angular velocity slots
    rev_ids: np.ndarray
    rev_pose: np.ndarray
    offsets: np.ndarray  # (J, 3) joint origin in the parent frame
    attach: np.ndarray  # (J, 3) body centre in the joint frame
    mass_fraction: np.ndarray
    parents: np.ndarray


_LAYOUTS: dict[str, _TreeLayout] = {}


def _tree_layout(skeleton: Skeleton) -> _TreeLayout:
    if skeleton.name not in _LAYOUTS:
        depth = {}
        for j in skeleton.joints:
            depth[j.id] = 0 if j.parent < 0 else depth[j.parent] + 1
        levels = []
        for d in range(1, max(depth.values()) + 1):
            ids = [j.id for j in skeleton.joints if depth[j.id] == d]
            levels.append((np.array(ids), np.array([skeleton.joints[i].parent for i in ids])))
        sph = [j for j in skeleton.joints if j.type == "spherical"]
        rev = [j for j in skeleton.joints if j.type == "revolute"]
        mass = np.array([b.mass for b in skeleton.bodies])
        _LAYOUTS[skeleton.name] = _TreeLayout(
            levels=tuple(levels),
            sph_ids=np.array([j.id for j in sph]),
            sph_pose=np.array([j.pose_offset for j in sph])[:, None] + np.arange(4),
            sph_vel=np.array([j.pose_offset for j in sph])[:, None] + np.arange(3),
            rev_ids=np.array([j.id for j in rev]),
            rev_pose=np.array([j.pose_offset for j in rev]),
            offsets=np.array([j.offset for j in skeleton.joints]),
            attach=np.array([b.attach for b in skeleton.bodies]),
            mass_fraction=mass / mass.sum(),
            parents=parent_indices(skeleton),
        )
    return _LAYOUTS[skeleton.name]


def state_from_clip(skeleton: Skeleton, pose: np.ndarray, vel: np.ndarray) -> CharacterState:
    """Forward kinematics of positions and velocities for poses/velocities (..., 43).

    Joint j: R_j = R_parent·R_local, p_j = p_parent + R_parent·offset_j,
    ω_j = ω_parent + R_j·ω_local (ω_local is child-frame), v_j = v_parent + ω_parent × (p_j −
    p_parent); body centre c_j = p_j + R_j·attach_j with velocity v_j + ω_j × (c_j − p_j).
    Joints of one depth in the tree are done together.
    """
    lay = _tree_layout(skeleton)
    pose = np.asarray(pose, dtype=float)
    vel = np.asarray(vel, dtype=float)
    lead = pose.shape[:-1]
    n = skeleton.num_joints
    root = skeleton.joints[0].pose_offset
    # Local rotations and child-frame angular velocities of every joint (fixed: identity, 0).
    local = np.zeros(lead + (n, 3, 3))
    local[..., :, [0, 1, 2], [0, 1, 2]] = 1.0
    local[..., 0, :, :] = quat.to_matrix(quat.normalize(pose[..., root + 3 : root + 7]))
    local[..., lay.sph_ids, :, :] = quat.to_matrix(quat.normalize(pose[..., lay.sph_pose]))
    theta = pose[..., lay.rev_pose]  # revolute: rotation about local z
    c, s = np.cos(theta), np.sin(theta)
    local[..., lay.rev_ids, 0, 0], local[..., lay.rev_ids, 0, 1] = c, -s
    local[..., lay.rev_ids, 1, 0], local[..., lay.rev_ids, 1, 1] = s, c
    w_local = np.zeros(lead + (n, 3))
    w_local[..., lay.sph_ids, :] = vel[..., lay.sph_vel]
    w_local[..., lay.rev_ids, 2] = vel[..., lay.rev_pose]

    rot = np.empty(lead + (n, 3, 3))
    pos, omega, vjoint = np.empty(lead + (n, 3)), np.empty(lead + (n, 3)), np.empty(lead + (n, 3))
    rot[..., 0, :, :] = local[..., 0, :, :]
    pos[..., 0, :] = pose[..., root : root + 3]
    vjoint[..., 0, :] = vel[..., root : root + 3]
    omega[..., 0, :] = vel[..., root + 3 : root + 6]
    for ids, par in lay.levels:
        rp = rot[..., par, :, :]
        rot[..., ids, :, :] = rp @ local[..., ids, :, :]
        d = (rp @ lay.offsets[ids][..., None])[..., 0]
        pos[..., ids, :] = pos[..., par, :] + d
        w = (rot[..., ids, :, :] @ w_local[..., ids, :, None])[..., 0]
        omega[..., ids, :] = omega[..., par, :] + w
        vjoint[..., ids, :] = vjoint[..., par, :] + cross(omega[..., par, :], d)
    arm = (rot @ lay.attach[..., None])[..., 0]
    body_vel = vjoint + cross(omega, arm)
    body_pos = pos + arm
    return CharacterState(
        joint_pos=pos,
        body_pos=body_pos,
        body_rot=rot,
        body_vel=body_vel,
        body_angvel=omega,
        root_vel=vjoint[..., 0, :],
        revolute_angle=theta,
        revolute_rate=vel[..., lay.rev_pose],
        com_pos=lay.mass_fraction @ body_pos,
        com_vel=lay.mass_fraction @ body_vel,
        local_rot=local_rotations(rot, lay.parents),
        local_angvel=local_angular_velocities(rot, omega, lay.parents),
    )


def parent_indices(skeleton: Skeleton) -> np.ndarray:
    """Parent joint id of joints 1..J−1."""
    return np.array([j.parent for j in skeleton.joints[1:]], dtype=int)
