"""Forward kinematics of clip poses and velocities, compiled with numba (state_from_clip).

Per joint j in id order (parents first): R_j = R_parent·R_local, p_j = p_parent +
R_parent·offset_j, ω_j = ω_parent + R_j·ω_local (ω_local is child-frame), v_j = v_parent +
ω_parent × (p_j − p_parent); body centre c_j = p_j + R_j·attach_j moving at v_j + ω_j ×
(c_j − p_j). R_local: the root's and spherical joints' quaternions (w, x, y, z), a revolute
joint's rotation about local z, identity for fixed joints.
"""

import math

import numpy as np
from numba import njit

ROOT, SPHERICAL, REVOLUTE, FIXED = 0, 1, 2, 3


@njit(cache=True)
def _quat_matrix(q0, q1, q2, q3, out):
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    w, x, y, z = q0 / n, q1 / n, q2 / n, q3 / n
    out[0, 0] = 1 - 2 * (y * y + z * z)
    out[0, 1] = 2 * (x * y - w * z)
    out[0, 2] = 2 * (x * z + w * y)
    out[1, 0] = 2 * (x * y + w * z)
    out[1, 1] = 1 - 2 * (x * x + z * z)
    out[1, 2] = 2 * (y * z - w * x)
    out[2, 0] = 2 * (x * z - w * y)
    out[2, 1] = 2 * (y * z + w * x)
    out[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def clip_forward_kinematics(
    pose, vel, kind, parent, slot, offsets, attach, mass_fraction,
    joint_pos, body_pos, body_rot, body_vel, body_angvel, root_vel, local_rot, local_angvel,
    com_pos, com_vel,
):  # fmt: skip
    """Fill the outputs (leading dim N) from poses and velocities (N, 43)."""
    nj = kind.shape[0]
    local = np.empty((3, 3))
    w_local = np.empty(3)
    vjoint = np.empty((nj, 3))
    for b in range(pose.shape[0]):
        p, v = pose[b], vel[b]
        for j in range(nj):
            o = slot[j]
            w_local[:] = 0.0
            if kind[j] == ROOT:
                _quat_matrix(p[o + 3], p[o + 4], p[o + 5], p[o + 6], body_rot[b, j])
                for i in range(3):
                    joint_pos[b, j, i] = p[o + i]
                    vjoint[j, i] = v[o + i]
                    body_angvel[b, j, i] = v[o + 3 + i]
                continue
            if kind[j] == SPHERICAL:
                _quat_matrix(p[o], p[o + 1], p[o + 2], p[o + 3], local)
                for i in range(3):
                    w_local[i] = v[o + i]
            elif kind[j] == REVOLUTE:
                c, s = math.cos(p[o]), math.sin(p[o])
                local[:] = 0.0
                local[0, 0], local[0, 1], local[1, 0], local[1, 1], local[2, 2] = c, -s, s, c, 1.0
                w_local[2] = v[o]
            else:
                local[:] = 0.0
                local[0, 0], local[1, 1], local[2, 2] = 1.0, 1.0, 1.0
            q = parent[j]
            rp = body_rot[b, q]
            for r in range(3):
                for c in range(3):
                    body_rot[b, j, r, c] = (
                        rp[r, 0] * local[0, c] + rp[r, 1] * local[1, c] + rp[r, 2] * local[2, c]
                    )
            rj = body_rot[b, j]
            wq = body_angvel[b, q]
            d = np.empty(3)
            for i in range(3):
                d[i] = (
                    rp[i, 0] * offsets[j, 0] + rp[i, 1] * offsets[j, 1] + rp[i, 2] * offsets[j, 2]
                )
                joint_pos[b, j, i] = joint_pos[b, q, i] + d[i]
                body_angvel[b, j, i] = (
                    wq[i] + rj[i, 0] * w_local[0] + rj[i, 1] * w_local[1] + rj[i, 2] * w_local[2]
                )
            vjoint[j, 0] = vjoint[q, 0] + wq[1] * d[2] - wq[2] * d[1]
            vjoint[j, 1] = vjoint[q, 1] + wq[2] * d[0] - wq[0] * d[2]
            vjoint[j, 2] = vjoint[q, 2] + wq[0] * d[1] - wq[1] * d[0]
            for r in range(3):  # local_rot = R_qᵀ·R_j = local; ω_local in the child frame
                for c in range(3):
                    local_rot[b, j - 1, r, c] = local[r, c]
                local_angvel[b, j - 1, r] = w_local[r]
        for i in range(3):
            root_vel[b, i] = vjoint[0, i]
            com_pos[b, i] = 0.0
            com_vel[b, i] = 0.0
        for j in range(nj):
            r = body_rot[b, j]
            w = body_angvel[b, j]
            arm = np.empty(3)
            for i in range(3):
                arm[i] = r[i, 0] * attach[j, 0] + r[i, 1] * attach[j, 1] + r[i, 2] * attach[j, 2]
                body_pos[b, j, i] = joint_pos[b, j, i] + arm[i]
            body_vel[b, j, 0] = vjoint[j, 0] + w[1] * arm[2] - w[2] * arm[1]
            body_vel[b, j, 1] = vjoint[j, 1] + w[2] * arm[0] - w[0] * arm[2]
            body_vel[b, j, 2] = vjoint[j, 2] + w[0] * arm[1] - w[1] * arm[0]
            for i in range(3):
                com_pos[b, i] += mass_fraction[j] * body_pos[b, j, i]
                com_vel[b, i] += mass_fraction[j] * body_vel[b, j, i]
