"""The per-step kernels of step_kernel.py, looped over the slots of a batched env (vector.py).

Each function is one compiled call per step for the whole batch; slot i gets exactly the
numbers the single env's call of the same step_kernel function gives (same code, same inputs).
Arrays carry the slot as their first axis.
"""

from numba import njit

from mimic.envs import step_kernel as sk


@njit(cache=True)
def targets(actions, mean, half_range, spherical, revolute, ctrl):
    for i in range(actions.shape[0]):
        sk.expmap_targets(actions[i], mean, half_range, spherical, revolute, ctrl[i])


@njit(cache=True)
def read_states(
    xpos, xipos, xmat, sensordata, subtree_com, qvel,
    body_ids, parents, vel_adr, root_dof, mass_fraction,
    joint_pos, body_pos, body_rot, body_vel, body_angvel, local_rot, local_angvel,
    root_vel, misc,
):  # fmt: skip
    for i in range(xpos.shape[0]):
        root_vel[i] = sk.read_state(
            xpos[i], xipos[i], xmat[i], sensordata[i], subtree_com[i], qvel[i],
            body_ids, parents, vel_adr, root_dof, mass_fraction,
            joint_pos[i], body_pos[i], body_rot[i], body_vel[i], body_angvel[i],
            local_rot[i], local_angvel[i], misc[i],
        )  # fmt: skip


@njit(cache=True)
def observations(
    joint_pos, body_pos, body_rot, body_vel, body_angvel, misc, world_root, out, start
):
    for i in range(out.shape[0]):
        sk.observation(
            joint_pos[i], body_pos[i], body_rot[i], body_vel[i], body_angvel[i],
            misc[i, sk.MISC_HEADING], world_root, out[i], start,
        )  # fmt: skip


@njit(cache=True)
def amp_transitions(
    joint_pos, body_pos, body_rot, body_angvel, local_rot, local_angvel, root_vel,
    rev_angle, rev_rate, misc, local_root,
    spherical, pose_sph_normal, pose_sph_tangent, pose_rev, end_effectors, vel_sph, vel_rev,
    turned, cur, prev, prev_heading, out,
):  # fmt: skip
    """out[i] = (s_t, s_{t−1}) of slot i; this step's block and heading become the previous."""
    for i in range(out.shape[0]):
        h = misc[i, sk.MISC_HEADING]
        sk.amp_state_block(
            joint_pos[i], body_pos[i], body_rot[i], body_angvel[i], local_rot[i],
            local_angvel[i], root_vel[i], rev_angle[i], rev_rate[i], h, local_root,
            spherical, pose_sph_normal, pose_sph_tangent, pose_rev, end_effectors, vel_sph,
            vel_rev, cur,
        )  # fmt: skip
        sk.amp_transition(cur, prev[i], h - prev_heading[i], turned, out[i])
        prev[i] = cur
        prev_heading[i] = h


@njit(cache=True)
def imitation_errors(
    joint_pos, body_rot, body_vel, body_angvel, local_rot, local_angvel, root_vel, misc,
    mass_fraction, joint_weights, end_effectors, rows, offset, errors,
):  # fmt: skip
    for i in range(errors.shape[0]):
        sk.imitation_errors(
            joint_pos[i], body_rot[i], body_vel[i], body_angvel[i], local_rot[i],
            local_angvel[i], root_vel[i], misc[i, sk.MISC_HEADING], mass_fraction,
            joint_weights, end_effectors, rows[i], offset[i], errors[i],
        )  # fmt: skip


@njit(cache=True)
def dtw_steps(dtw, samples, k, joint_pos, rows, offset, aligned, cost):
    """Step k[i]'s pose samples into slot i's running DTW; cost[i] = its frame cost."""
    for i in range(cost.shape[0]):
        cost[i] = sk.dtw_append(
            dtw[i], samples[i, 0], samples[i, 1], k[i], joint_pos[i], rows[i], offset[i]
        )
        aligned[i] += cost[i]
