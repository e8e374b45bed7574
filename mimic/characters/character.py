"""`load_character(name) -> Character`: the MuJoCo model and the clip <-> MuJoCo mappings.

Clip pose/velocity vectors (43 slots, y-up, see skeleton.py) map to MuJoCo qpos (43) and
qvel (34) of the z-up model built by mjcf.py:
- root position: C·p; root orientation: C ⊗ q (C = +90° about x, mjcf.py);
- root linear velocity: C·v (world); root angular velocity: MuJoCo's free joint takes it in
  the root body's frame, R(q)ᵀ·ω;
- spherical joint: quaternion <-> three hinge angles, local angular velocity <-> hinge rates
  (euler.py); revolute joint: angle and rate as they are.
"""

from dataclasses import dataclass, field
from functools import cached_property

import mujoco
import numpy as np

from mimic import quat
from mimic.characters import euler
from mimic.characters.mjcf import TIMESTEP, build_mjcf, hinge_names
from mimic.characters.skeleton import Skeleton, load_skeleton

C_QUAT = np.array([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0])  # clip y-up -> MuJoCo z-up
C_MAT = quat.to_matrix(C_QUAT)


@dataclass(eq=False)
class Character:
    skeleton: Skeleton
    model: mujoco.MjModel
    _data: mujoco.MjData = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._data = mujoco.MjData(self.model)
        m = self.model
        self.body_ids = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, j.name) for j in self.skeleton.joints]
        )
        # Per joint: first qpos / qvel address (spherical: that of its x hinge).
        self._qpos_adr, self._dof_adr = {}, {}
        for j in self.skeleton.joints:
            name = j.name + ("_x" if j.type == "spherical" else "")
            if j.type == "fixed":
                continue
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            self._qpos_adr[j.id] = int(m.jnt_qposadr[jid])
            self._dof_adr[j.id] = int(m.jnt_dofadr[jid])

    @property
    def name(self) -> str:
        return self.skeleton.name

    @cached_property
    def actuator_names(self) -> list[str]:
        return hinge_names(self.skeleton)

    # -- pose <-> qpos -------------------------------------------------------------------

    def pose_to_qpos(self, pose: np.ndarray) -> np.ndarray:
        pose = np.asarray(pose, dtype=float)
        qpos = np.zeros(pose.shape[:-1] + (self.model.nq,))
        for j in self.skeleton.joints:
            o = j.pose_offset
            if j.type == "fixed":
                continue
            a = self._qpos_adr[j.id]
            if j.type == "none":
                qpos[..., a : a + 3] = pose[..., o : o + 3] @ C_MAT.T
                qpos[..., a + 3 : a + 7] = quat.multiply(C_QUAT, pose[..., o + 3 : o + 7])
            elif j.type == "spherical":
                qpos[..., a : a + 3] = euler.quat_to_xyz(pose[..., o : o + 4])
            else:
                qpos[..., a] = pose[..., o]
        return qpos

    def qpos_to_pose(self, qpos: np.ndarray) -> np.ndarray:
        """Inverse of pose_to_qpos; quaternions come back with w >= 0."""
        qpos = np.asarray(qpos, dtype=float)
        pose = np.zeros(qpos.shape[:-1] + (self.skeleton.pose_size,))
        for j in self.skeleton.joints:
            o = j.pose_offset
            if j.type == "fixed":
                continue
            a = self._qpos_adr[j.id]
            if j.type == "none":
                pose[..., o : o + 3] = qpos[..., a : a + 3] @ C_MAT
                q = quat.multiply(quat.conjugate(C_QUAT), qpos[..., a + 3 : a + 7])
                pose[..., o + 3 : o + 7] = _positive_w(quat.normalize(q))
            elif j.type == "spherical":
                pose[..., o : o + 4] = _positive_w(euler.xyz_to_quat(qpos[..., a : a + 3]))
            else:
                pose[..., o] = qpos[..., a]
        return pose

    # -- velocity <-> qvel ---------------------------------------------------------------

    def velocity_to_qvel(self, pose: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Clip velocity (43 slots) at `pose` -> MuJoCo qvel."""
        pose, vel = np.asarray(pose, dtype=float), np.asarray(vel, dtype=float)
        qvel = np.zeros(vel.shape[:-1] + (self.model.nv,))
        qpos = self.pose_to_qpos(pose)
        for j in self.skeleton.joints:
            o = j.pose_offset
            if j.type == "fixed":
                continue
            d = self._dof_adr[j.id]
            if j.type == "none":
                qvel[..., d : d + 3] = vel[..., o : o + 3] @ C_MAT.T
                root_rot = quat.to_matrix(pose[..., o + 3 : o + 7])
                qvel[..., d + 3 : d + 6] = np.einsum(
                    "...ji,...j->...i", root_rot, vel[..., o + 3 : o + 6]
                )
            elif j.type == "spherical":
                angles = qpos[..., self._qpos_adr[j.id] : self._qpos_adr[j.id] + 3]
                qvel[..., d : d + 3] = euler.angvel_to_rates(angles, vel[..., o : o + 3])
            else:
                qvel[..., d] = vel[..., o]
        return qvel

    def qvel_to_velocity(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """MuJoCo qvel at `qpos` -> clip velocity (43 slots, zero pads)."""
        qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
        vel = np.zeros(qvel.shape[:-1] + (self.skeleton.pose_size,))
        for j in self.skeleton.joints:
            o = j.pose_offset
            if j.type == "fixed":
                continue
            a, d = self._qpos_adr[j.id], self._dof_adr[j.id]
            if j.type == "none":
                vel[..., o : o + 3] = qvel[..., d : d + 3] @ C_MAT
                q_clip = quat.multiply(quat.conjugate(C_QUAT), qpos[..., a + 3 : a + 7])
                root_rot = quat.to_matrix(quat.normalize(q_clip))
                vel[..., o + 3 : o + 6] = np.einsum(
                    "...ij,...j->...i", root_rot, qvel[..., d + 3 : d + 6]
                )
            elif j.type == "spherical":
                vel[..., o : o + 3] = euler.rates_to_angvel(
                    qpos[..., a : a + 3], qvel[..., d : d + 3]
                )
            else:
                vel[..., o] = qvel[..., d]
        return vel

    # -- kinematics ----------------------------------------------------------------------

    def joint_positions(self, pose: np.ndarray) -> np.ndarray:
        """Joint origins (15, 3) in the clip's y-up frame, by MuJoCo's forward kinematics;
        (..., 15, 3) for a batch of poses."""
        qpos = self.pose_to_qpos(pose)
        flat = qpos.reshape(-1, self.model.nq)
        out = np.empty((len(flat), len(self.body_ids), 3))
        for k, q in enumerate(flat):
            self._data.qpos[:] = q
            mujoco.mj_kinematics(self.model, self._data)
            out[k] = self._data.xpos[self.body_ids] @ C_MAT  # body origin = joint origin
        return out.reshape(qpos.shape[:-1] + (len(self.body_ids), 3))


def _positive_w(q: np.ndarray) -> np.ndarray:
    return np.where(q[..., :1] < 0.0, -q, q)


def load_character(name: str = "humanoid3d", timestep: float = TIMESTEP) -> Character:
    skeleton = load_skeleton(name)
    model = mujoco.MjModel.from_xml_string(build_mjcf(skeleton, timestep))
    return Character(skeleton=skeleton, model=model)
