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

from dataclasses import dataclass, fields

import mujoco
import numpy as np

from mimic import quat
from mimic.characters.character import C_MAT, Character
from mimic.characters.skeleton import Skeleton

_Z = np.array([0.0, 0.0, 1.0])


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

    def take(self, index) -> "CharacterState":
        """The state(s) at `index` of the leading batch dimension."""
        return CharacterState(*(getattr(self, f.name)[index] for f in fields(self)))

    def translated(self, offset: np.ndarray) -> "CharacterState":
        """The same state moved by `offset` (3,) in the world."""
        o = np.asarray(offset, dtype=float)
        return _replace(
            self,
            joint_pos=self.joint_pos + o[..., None, :],
            body_pos=self.body_pos + o[..., None, :],
            com_pos=self.com_pos + o,
        )

    @property
    def root_pos(self) -> np.ndarray:
        return self.joint_pos[..., 0, :]

    @property
    def root_rot(self) -> np.ndarray:
        return self.body_rot[..., 0, :, :]


def _replace(state: CharacterState, **changes) -> CharacterState:
    values = {f.name: getattr(state, f.name) for f in fields(state)}
    values.update(changes)
    return CharacterState(**values)


# -- heading -----------------------------------------------------------------------------


def heading(root_rot: np.ndarray) -> np.ndarray:
    """Heading angle(s) of root rotation matrices (..., 3, 3)."""
    return np.arctan2(-root_rot[..., 2, 0], root_rot[..., 0, 0])


def heading_rotate(v: np.ndarray, h: np.ndarray) -> np.ndarray:
    """H·v: rotate vectors (..., 3) about y by −h; h broadcasts over the vector dims."""
    c, s = np.cos(h), np.sin(h)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([c * x - s * z, y, s * x + c * z], axis=-1)


def heading_matrix(h: np.ndarray) -> np.ndarray:
    """H as matrices (..., 3, 3)."""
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


def local_rotations(state: CharacterState, parents: np.ndarray) -> np.ndarray:
    """R_parentᵀ·R_child (..., J−1, 3, 3) for joints 1..J−1."""
    rp = state.body_rot[..., parents, :, :]
    return np.swapaxes(rp, -1, -2) @ state.body_rot[..., 1:, :, :]


def local_angular_velocities(state: CharacterState, parents: np.ndarray) -> np.ndarray:
    """Child-frame joint angular velocity R_childᵀ·(ω_child − ω_parent), (..., J−1, 3)."""
    rel = state.body_angvel[..., 1:, :] - state.body_angvel[..., parents, :]
    return np.einsum("...ji,...j->...i", state.body_rot[..., 1:, :, :], rel)


# -- from MuJoCo ---------------------------------------------------------------------------


class MujocoStateReader:
    """Reads a CharacterState from MjData whose kinematics, COM positions and COM velocities
    are current (mj_kinematics, mj_comPos, mj_comVel, or mj_forward)."""

    def __init__(self, character: Character):
        m = character.model
        sk = character.skeleton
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

    def read(self, data: mujoco.MjData) -> CharacterState:
        b = self.body_ids
        com = data.subtree_com[self.root_body]
        cvel = data.cvel[b]
        xipos = data.xipos[b]
        # cvel is (ω, v) with v the velocity of the point at the root subtree's COM.
        vel_mj = cvel[:, 3:] + np.cross(cvel[:, :3], xipos - com)
        body_vel = vel_mj @ C_MAT
        return CharacterState(
            joint_pos=data.xpos[b] @ C_MAT,
            body_pos=xipos @ C_MAT,
            body_rot=C_MAT.T @ data.xmat[b].reshape(-1, 3, 3),
            body_vel=body_vel,
            body_angvel=cvel[:, :3] @ C_MAT,
            root_vel=data.qvel[self.root_dof : self.root_dof + 3] @ C_MAT,
            revolute_angle=data.qpos[self.revolute_qpos].copy(),
            revolute_rate=data.qvel[self.revolute_dof].copy(),
            com_pos=com @ C_MAT,
            com_vel=self.mass_fraction @ body_vel,
        )


# -- from a clip pose and velocity (numpy only) ----------------------------------------------


def state_from_clip(skeleton: Skeleton, pose: np.ndarray, vel: np.ndarray) -> CharacterState:
    """Forward kinematics of positions and velocities for poses/velocities (..., 43).

    Joint j: R_j = R_parent·R_local, p_j = p_parent + R_parent·offset_j,
    ω_j = ω_parent + R_j·ω_local (ω_local is child-frame), v_j = v_parent + ω_parent × (p_j −
    p_parent); body centre c_j = p_j + R_j·attach_j with velocity v_j + ω_j × (c_j − p_j).
    """
    pose = np.asarray(pose, dtype=float)
    vel = np.asarray(vel, dtype=float)
    lead = pose.shape[:-1]
    n = skeleton.num_joints
    rot = np.zeros(lead + (n, 3, 3))
    pos = np.zeros(lead + (n, 3))
    omega = np.zeros(lead + (n, 3))
    vjoint = np.zeros(lead + (n, 3))
    rev_angle, rev_rate = [], []
    for j in skeleton.joints:
        o = j.pose_offset
        if j.type == "none":
            pos[..., j.id, :] = pose[..., o : o + 3]
            rot[..., j.id, :, :] = quat.to_matrix(quat.normalize(pose[..., o + 3 : o + 7]))
            vjoint[..., j.id, :] = vel[..., o : o + 3]
            omega[..., j.id, :] = vel[..., o + 3 : o + 6]
            continue
        p = j.parent
        rp = rot[..., p, :, :]
        if j.type == "spherical":
            local = quat.to_matrix(quat.normalize(pose[..., o : o + 4]))
            w_local = vel[..., o : o + 3]
        elif j.type == "revolute":
            local = quat.to_matrix(quat.about_axis(_Z, pose[..., o]))
            w_local = vel[..., o, None] * _Z
            rev_angle.append(pose[..., o])
            rev_rate.append(vel[..., o])
        else:  # fixed
            local = np.broadcast_to(np.eye(3), lead + (3, 3))
            w_local = np.zeros(lead + (3,))
        rot[..., j.id, :, :] = rp @ local
        d = np.einsum("...ij,j->...i", rp, np.asarray(j.offset))
        pos[..., j.id, :] = pos[..., p, :] + d
        omega[..., j.id, :] = omega[..., p, :] + np.einsum(
            "...ij,...j->...i", rot[..., j.id, :, :], w_local
        )
        vjoint[..., j.id, :] = vjoint[..., p, :] + np.cross(omega[..., p, :], d)
    attach = np.array([b.attach for b in skeleton.bodies])
    arm = np.einsum("...kij,kj->...ki", rot, attach)
    body_vel = vjoint + np.cross(omega, arm)
    body_pos = pos + arm
    mass = np.array([b.mass for b in skeleton.bodies])
    frac = mass / mass.sum()
    return CharacterState(
        joint_pos=pos,
        body_pos=body_pos,
        body_rot=rot,
        body_vel=body_vel,
        body_angvel=omega,
        root_vel=vjoint[..., 0, :],
        revolute_angle=np.stack(rev_angle, axis=-1),
        revolute_rate=np.stack(rev_rate, axis=-1),
        com_pos=np.einsum("k,...ki->...i", frac, body_pos),
        com_vel=np.einsum("k,...ki->...i", frac, body_vel),
    )


def parent_indices(skeleton: Skeleton) -> np.ndarray:
    """Parent joint id of joints 1..J−1."""
    return np.array([j.parent for j in skeleton.joints[1:]], dtype=int)
