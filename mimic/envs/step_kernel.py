"""The per-step work on the simulated character, compiled with numba.

One call per env step reads MuJoCo's arrays and writes the policy observation, the AMP
features of the current state, the imitation error terms against the reference step, and the
bookkeeping numbers. The math is that of the numpy functions that work on CharacterState
batches (character_state.py, observation.py, amp_features.py, reward.py); numpy's per-call cost
on these small arrays is what this file removes (tests check both give the same numbers).

Frames: MuJoCo world vectors map to the clip frame as (x, y, z)_clip = (x, z, −y)_mj, body
rotations as R_clip = Cᵀ·R_mj, i.e. rows (r0, r2, −r1). H is the rotation about y by −heading.
"""

import math

import numpy as np
from numba import njit

# Layout of the reference row (ReferenceTrack.rows) and of `misc`.
REF_ROOT_ROT, REF_LOCAL_ROT = 0, 9  # 3×3, then 14 × 3×3
REF_ROOT_ANGVEL, REF_LOCAL_ANGVEL = 135, 138  # 3, then 14 × 3
REF_EE, REF_ROOT_POS, REF_ROOT_VEL, REF_COM_VEL = 180, 192, 195, 198  # 4 × 3, 3, 3, 3
REF_JOINT_POS = 201  # 15 × 3
REF_ROW = 246
MISC_PEAK_VELOCITY, MISC_COM, MISC_HEADING, MISC_ROOT = 0, 1, 4, 5  # 1, 3, 1, 3
MISC_SIZE = 8
ERRORS = ("pose", "velocity", "end_effector", "root", "com")


@njit(cache=True)
def _clip_vec(v, out):
    out[0] = v[0]
    out[1] = v[2]
    out[2] = -v[1]


@njit(cache=True)
def _h_rotate(c, s, x, y, z, out, at):
    """out[at:at+3] = H·(x, y, z); c, s = cos, sin of the heading."""
    out[at] = c * x - s * z
    out[at + 1] = y
    out[at + 2] = s * x + c * z


@njit(cache=True)
def _angle_sq(a, b):
    """θ² of aᵀ·b for rotation matrices a, b: cos θ = (tr(aᵀb) − 1)/2."""
    tr = 0.0
    for i in range(3):
        for j in range(3):
            tr += a[i, j] * b[i, j]
    cos = min(max(0.5 * (tr - 1.0), -1.0), 1.0)
    return math.acos(cos) ** 2


@njit(cache=True)
def read_state(
    xpos, xipos, xmat, sensordata, subtree_com, qvel,
    body_ids, parents, vel_adr, root_dof, mass_fraction,
    joint_pos, body_pos, body_rot, body_vel, body_angvel, local_rot, local_angvel, misc,
):  # fmt: skip
    """Clip-frame joint origins, body centres, rotations, velocities, joint-local rotations
    R_parentᵀ·R_child and child-frame angular velocities R_childᵀ·(ω_child − ω_parent); misc
    gets the peak velocity component, the COM, the heading and the root position."""
    n = body_ids.shape[0]
    peak = 0.0
    for k in range(n):
        b = body_ids[k]
        _clip_vec(xpos[b], joint_pos[k])
        _clip_vec(xipos[b], body_pos[k])
        for c in range(3):
            body_rot[k, 0, c] = xmat[b, c]
            body_rot[k, 1, c] = xmat[b, 6 + c]
            body_rot[k, 2, c] = -xmat[b, 3 + c]
        _clip_vec(sensordata[vel_adr + 3 * k : vel_adr + 3 * k + 3], body_vel[k])
        a = vel_adr + 3 * (n + k)
        _clip_vec(sensordata[a : a + 3], body_angvel[k])
        for c in range(3):
            peak = max(peak, abs(body_vel[k, c]), abs(body_angvel[k, c]))
    for j in range(1, n):
        p = parents[j - 1]
        for r in range(3):
            for c in range(3):
                s = 0.0
                for i in range(3):
                    s += body_rot[p, i, r] * body_rot[j, i, c]
                local_rot[j - 1, r, c] = s
        for c in range(3):
            s = 0.0
            for i in range(3):
                s += body_rot[j, i, c] * (body_angvel[j, i] - body_angvel[p, i])
            local_angvel[j - 1, c] = s
    misc[MISC_PEAK_VELOCITY] = peak
    com = np.empty(3)
    _clip_vec(subtree_com[body_ids[0]], com)
    for c in range(3):
        misc[MISC_COM + c] = com[c]
        misc[MISC_ROOT + c] = joint_pos[0, c]
    misc[MISC_HEADING] = math.atan2(-body_rot[0, 2, 0], body_rot[0, 0, 0])
    root_vel = np.empty(3)
    _clip_vec(qvel[root_dof : root_dof + 3], root_vel)
    return root_vel


@njit(cache=True)
def observation(joint_pos, body_pos, body_rot, body_vel, body_angvel, h, world_root, out, start):
    """out[start:start+226]: root height, 15 × (H·pos, H·normal, H·tangent), 15 × (H·vel,
    H·angvel); the root body's rotation and velocities in the world with `world_root`."""
    c, s = math.cos(h), math.sin(h)
    n = body_pos.shape[0]
    root = joint_pos[0]
    out[start] = root[1]
    for k in range(n):
        o = start + 1 + 9 * k
        _h_rotate(
            c,
            s,
            body_pos[k, 0] - root[0],
            body_pos[k, 1] - root[1],
            body_pos[k, 2] - root[2],
            out,
            o,
        )
        v = start + 1 + 9 * n + 6 * k
        if k == 0 and world_root:
            for i in range(3):
                out[o + 3 + i] = body_rot[0, i, 1]
                out[o + 6 + i] = body_rot[0, i, 0]
                out[v + i] = body_vel[0, i]
                out[v + 3 + i] = body_angvel[0, i]
        else:
            r = body_rot[k]
            _h_rotate(c, s, r[0, 1], r[1, 1], r[2, 1], out, o + 3)
            _h_rotate(c, s, r[0, 0], r[1, 0], r[2, 0], out, o + 6)
            _h_rotate(c, s, body_vel[k, 0], body_vel[k, 1], body_vel[k, 2], out, v)
            _h_rotate(c, s, body_angvel[k, 0], body_angvel[k, 1], body_angvel[k, 2], out, v + 3)


@njit(cache=True)
def amp_state_block(
    joint_pos, body_pos, body_rot, body_angvel, local_rot, local_angvel, root_vel,
    rev_angle, rev_rate, h, local_root,
    spherical, pose_sph_normal, pose_sph_tangent, pose_rev, end_effectors, vel_sph, vel_rev,
    out,
):  # fmt: skip
    """out (113) = pose block (71) + velocity block (42) of one state in its own heading
    frame (amp_features.py gives the layout)."""
    c, s = math.cos(h), math.sin(h)
    out[:] = 0.0
    root = joint_pos[0]
    out[0] = root[1]
    r = body_rot[0]
    if local_root:
        _h_rotate(c, s, r[0, 1], r[1, 1], r[2, 1], out, 1)
        _h_rotate(c, s, r[0, 0], r[1, 0], r[2, 0], out, 4)
        _h_rotate(c, s, root_vel[0], root_vel[1], root_vel[2], out, 71)
        w = body_angvel[0]
        _h_rotate(c, s, w[0], w[1], w[2], out, 74)
    else:
        for i in range(3):
            out[1 + i] = r[i, 1]
            out[4 + i] = r[i, 0]
            out[71 + i] = root_vel[i]
            out[74 + i] = body_angvel[0, i]
    for q in range(spherical.shape[0]):
        lr = local_rot[spherical[q]]
        for i in range(3):
            out[pose_sph_normal[q, i]] = lr[i, 1]
            out[pose_sph_tangent[q, i]] = lr[i, 0]
            out[71 + vel_sph[q, i]] = local_angvel[spherical[q], i]
    for q in range(pose_rev.shape[0]):
        out[pose_rev[q]] = rev_angle[q]
        out[71 + vel_rev[q]] = rev_rate[q]
    for e in range(end_effectors.shape[0]):
        b = end_effectors[e]
        at = 71 - 3 * end_effectors.shape[0] + 3 * e
        _h_rotate(
            c,
            s,
            body_pos[b, 0] - root[0],
            body_pos[b, 1] - root[1],
            body_pos[b, 2] - root[2],
            out,
            at,
        )


@njit(cache=True)
def amp_transition(cur, prev, dh, turned, out):
    """out (226) = [pose(t), pose(t−1), vel(t), vel(t−1)]: the previous state's heading-
    dependent vectors (slots `turned`) turned from its heading frame to the current one,
    a rotation about y by −dh, dh = h_t − h_{t−1}."""
    for i in range(71):
        out[i] = cur[i]
        out[71 + i] = prev[i]
    for i in range(42):
        out[142 + i] = cur[71 + i]
        out[184 + i] = prev[71 + i]
    c, s = math.cos(dh), math.sin(dh)
    for t in range(turned.shape[0]):
        a = turned[t]
        x, z = prev[a], prev[a + 2]
        at = 71 + a if a < 71 else 184 + a - 71
        out[at] = c * x - s * z
        out[at + 2] = s * x + c * z


@njit(cache=True)
def imitation_errors(
    joint_pos, body_rot, body_vel, body_angvel, local_rot, local_angvel, root_vel,
    h, mass_fraction, joint_weights, end_effectors, ref, offset, errors,
):  # fmt: skip
    """The five error terms of the imitation reward (reward.py) against a reference row."""
    n = joint_pos.shape[0]
    root_sq = _angle_sq(body_rot[0], ref[REF_ROOT_ROT : REF_ROOT_ROT + 9].reshape(3, 3))
    e_pose = joint_weights[0] * root_sq
    d_root_w = 0.0
    for i in range(3):
        d_root_w += (body_angvel[0, i] - ref[REF_ROOT_ANGVEL + i]) ** 2
    e_vel = joint_weights[0] * d_root_w
    for j in range(n - 1):
        a = REF_LOCAL_ROT + 9 * j
        e_pose += joint_weights[j + 1] * _angle_sq(local_rot[j], ref[a : a + 9].reshape(3, 3))
        d = 0.0
        for i in range(3):
            d += (local_angvel[j, i] - ref[REF_LOCAL_ANGVEL + 3 * j + i]) ** 2
        e_vel += joint_weights[j + 1] * d
    c, s = math.cos(h), math.sin(h)
    root = joint_pos[0]
    e_ee = 0.0
    p_hat = np.empty(3)
    for e in range(end_effectors.shape[0]):
        p = joint_pos[end_effectors[e]]
        _h_rotate(c, s, p[0] - root[0], p[1], p[2] - root[2], p_hat, 0)  # y: height
        for i in range(3):
            r = ref[REF_EE + 3 * e + i] + (offset[1] if i == 1 else 0.0)
            e_ee += (p_hat[i] - r) ** 2
    d_pos, d_vel, d_com = 0.0, 0.0, 0.0
    for i in range(3):
        d_pos += (root[i] - ref[REF_ROOT_POS + i] - offset[i]) ** 2
        d_vel += (root_vel[i] - ref[REF_ROOT_VEL + i]) ** 2
        com_vel = 0.0
        for k in range(n):
            com_vel += mass_fraction[k] * body_vel[k, i]
        d_com += (com_vel - ref[REF_COM_VEL + i]) ** 2
    errors[0] = e_pose
    errors[1] = e_vel
    errors[2] = e_ee
    errors[3] = d_pos + 0.1 * root_sq + 0.01 * d_vel + 0.001 * d_root_w
    errors[4] = d_com


@njit(cache=True)
def expmap_targets(action, mean, half_range, spherical, revolute, ctrl):
    """Box action -> position-actuator targets (action.py): exp-map (norm ≤ 2π) -> rotation
    R = I + A·[v]× + B·[v]×² -> hinge angles of R = Rx(a)·Ry(b)·Rz(c); angles as they are."""
    for q in range(spherical.shape[0]):
        k = spherical[q]
        v = np.empty(3)
        for i in range(3):
            v[i] = mean[k + i] + min(max(action[k + i], -1.0), 1.0) * half_range[k + i]
        theta = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if theta > 2.0 * math.pi:
            for i in range(3):
                v[i] *= 2.0 * math.pi / theta
            theta = 2.0 * math.pi
        t = max(theta, 1e-12)
        a = math.sin(t) / t
        b = 2.0 * (math.sin(0.5 * t) / t) ** 2
        x, y, z = v[0], v[1], v[2]
        r00 = 1.0 - b * (y * y + z * z)
        r01 = b * x * y - a * z
        r02 = b * x * z + a * y
        r12 = b * y * z - a * x
        r22 = 1.0 - b * (x * x + y * y)
        ctrl[k] = math.atan2(-r12, r22)
        ctrl[k + 1] = math.atan2(r02, math.sqrt(r00 * r00 + r01 * r01))
        ctrl[k + 2] = math.atan2(-r01, r00)
    for q in range(revolute.shape[0]):
        k = revolute[q]
        ctrl[k] = mean[k] + min(max(action[k], -1.0), 1.0) * half_range[k]


@njit(cache=True)
def _frame_cost(a, b):
    """Mean over entries of the Euclidean distance between two pose samples (J, 3)."""
    total = 0.0
    for j in range(a.shape[0]):
        total += math.sqrt(
            (a[j, 0] - b[j, 0]) ** 2 + (a[j, 1] - b[j, 1]) ** 2 + (a[j, 2] - b[j, 2]) ** 2
        )
    return total / a.shape[0]


@njit(cache=True)
def _pose_sample(joints, height_offset, out):
    """mimic.eval.pose_sample: (0, root height, 0), then joint origins minus the root."""
    out[0, 0], out[0, 1], out[0, 2] = 0.0, joints[0, 1] + height_offset, 0.0
    for j in range(1, joints.shape[0]):
        for i in range(3):
            out[j, i] = joints[j, i] - joints[0, i]


@njit(cache=True)
def dtw_append(row, col, sim_samples, ref_samples, k, sim_joints, ref, offset):
    """Add step k's pose samples to the running DTW of the episode (mimic.eval.dtw), kept as
    its frontier: on entry row[j] = D[k, j] and col[i] = D[i, k] (j, i ≤ k), on return
    row[j] = D[k+1, j] and col[i] = D[i, k+1] (j, i ≤ k+1), so D[n, n] = row[n] after the
    n-th sample. Column k+1 first (earlier simulated samples against the new reference one),
    then row k+1 (the new simulated sample against every reference one), the recursion
    D[i, j] = c(i-1, j-1) + min(D[i-1, j-1], D[i-1, j], D[i, j-1]) with D[0, 0] = 0 and the
    rest of row and column 0 ∞. Each step reads and writes two contiguous vectors instead of
    a column and a row of the whole table (strided, (T+2)² numbers per env). Returns the
    time-aligned frame cost of step k."""
    n = sim_joints.shape[0]
    _pose_sample(sim_joints, 0.0, sim_samples[k])
    _pose_sample(
        ref[REF_JOINT_POS : REF_JOINT_POS + 3 * n].reshape(n, 3), offset[1], ref_samples[k]
    )
    if k == 0:
        row[0] = col[0] = 0.0  # D[0, 0]
    up, old = np.inf, col[0]  # D[0, k+1]; D[0, k]
    for i in range(k):
        nxt = col[i + 1]  # D[i+1, k]
        up = _frame_cost(sim_samples[i], ref_samples[k]) + min(old, nxt, up)
        col[i + 1] = up  # D[i+1, k+1]
        old = nxt
    col[0] = np.inf  # D[0, k+1]
    row[k + 1] = col[k]  # D[k, k+1], from the column just made
    left, old = np.inf, row[0]  # D[k+1, 0]; D[k, 0]
    aligned = 0.0
    for j in range(k + 1):
        nxt = row[j + 1]  # D[k, j+1]
        c = _frame_cost(sim_samples[k], ref_samples[j])
        left = c + min(old, nxt, left)
        row[j + 1] = left  # D[k+1, j+1]
        old = nxt
        aligned = c
    row[0] = np.inf  # D[k+1, 0]
    col[k + 1] = row[k + 1]  # D[k+1, k+1]
    return aligned


def reference_rows(state, end_effector_features) -> np.ndarray:
    """(N, REF_ROW) rows of a batch of reference CharacterStates, in the layout above."""
    n = state.joint_pos.shape[0]
    parts = [
        state.root_rot.reshape(n, 9),
        state.local_rot.reshape(n, -1),
        state.body_angvel[:, 0, :],
        state.local_angvel.reshape(n, -1),
        end_effector_features.reshape(n, -1),
        state.root_pos,
        state.root_vel,
        state.com_vel,
        state.joint_pos.reshape(n, -1),
    ]
    rows = np.ascontiguousarray(np.concatenate(parts, axis=1))
    if rows.shape[1] != REF_ROW:
        raise ValueError(f"reference row of {rows.shape[1]} numbers, expected {REF_ROW}")
    return rows
