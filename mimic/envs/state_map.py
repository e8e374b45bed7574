"""Clip pose/velocity -> MuJoCo qpos/qvel in a few array operations (all spherical joints at
once); the same mapping as Character.pose_to_qpos / velocity_to_qvel, which loop over joints.

root: position C·p, orientation C ⊗ q, linear velocity C·v, angular velocity R(q)ᵀ·ω (MuJoCo's
free joint takes it in the body frame); spherical: hinge angles of the quaternion and hinge
rates of the child-frame angular velocity (mimic.characters.euler); revolute: as they are.
"""

import mujoco
import numpy as np

from mimic import quat
from mimic.characters import euler
from mimic.characters.character import C_MAT, C_QUAT, Character


class StateMap:
    def __init__(self, character: Character):
        m = character.model
        sph_pose, sph_qpos, sph_dof, rev_pose, rev_qpos, rev_dof = [], [], [], [], [], []
        for j in character.skeleton.joints:
            if j.type == "none":
                jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
                self.root_pose = j.pose_offset
                self.root_qpos = int(m.jnt_qposadr[jid])
                self.root_dof = int(m.jnt_dofadr[jid])
            elif j.type == "spherical":
                jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{j.name}_x")
                sph_pose.append(j.pose_offset)
                sph_qpos.append(int(m.jnt_qposadr[jid]))
                sph_dof.append(int(m.jnt_dofadr[jid]))
            elif j.type == "revolute":
                jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
                rev_pose.append(j.pose_offset)
                rev_qpos.append(int(m.jnt_qposadr[jid]))
                rev_dof.append(int(m.jnt_dofadr[jid]))
        # (S, 4) quaternion slots and (S, 3) hinge slots (the x, y, z hinges are consecutive)
        self.sph_pose = np.array(sph_pose)[:, None] + np.arange(4)
        self.sph_vel = np.array(sph_pose)[:, None] + np.arange(3)
        self.sph_qpos = np.array(sph_qpos)[:, None] + np.arange(3)
        self.sph_dof = np.array(sph_dof)[:, None] + np.arange(3)
        self.rev_pose, self.rev_qpos, self.rev_dof = map(np.array, (rev_pose, rev_qpos, rev_dof))
        self.nq, self.nv = m.nq, m.nv

    def qpos(self, pose: np.ndarray) -> np.ndarray:
        o, a = self.root_pose, self.root_qpos
        out = np.zeros(self.nq)
        out[a : a + 3] = C_MAT @ pose[o : o + 3]
        out[a + 3 : a + 7] = quat.multiply(C_QUAT, pose[o + 3 : o + 7])
        out[self.sph_qpos] = euler.quat_to_xyz(pose[self.sph_pose])
        out[self.rev_qpos] = pose[self.rev_pose]
        return out

    def qvel(self, qpos: np.ndarray, pose: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """qvel of clip velocity `vel` at `pose`, whose qpos is `qpos`."""
        o, d = self.root_pose, self.root_dof
        out = np.zeros(self.nv)
        out[d : d + 3] = C_MAT @ vel[o : o + 3]
        out[d + 3 : d + 6] = quat.to_matrix(pose[o + 3 : o + 7]).T @ vel[o + 3 : o + 6]
        out[self.sph_dof] = euler.angvel_to_rates(qpos[self.sph_qpos], vel[self.sph_vel])
        out[self.rev_dof] = vel[self.rev_pose]
        return out
