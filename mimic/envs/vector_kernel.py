"""The per-step kernels of step_kernel.py, looped over the slots of a batched env (vector.py).

Each function is one compiled call per step for the slots it is given: `ids`, the stepped
slots in order (all of them, or the active ones of a masked step). Slot ids[r] gets exactly
the numbers the single env's call of the same step_kernel function gives (same code, same
inputs). The per-slot arrays (state, actions) carry the slot as their first axis and are
indexed by ids[r]; the arrays made for this step (reference rows, step counts, results) have
one row per stepped slot and are indexed by r.
"""

from numba import njit

from mimic.envs import step_kernel as sk


@njit(cache=True)
def targets(ids, actions, mean, half_range, spherical, revolute, ctrl):
    for i in ids:
        sk.expmap_targets(actions[i], mean, half_range, spherical, revolute, ctrl[i])


@njit(cache=True)
def read_states(
    ids, xpos, xipos, xmat, sensordata, subtree_com, qvel,
    body_ids, parents, vel_adr, root_dof, mass_fraction,
    joint_pos, body_pos, body_rot, body_vel, body_angvel, local_rot, local_angvel,
    root_vel, misc,
):  # fmt: skip
    for i in ids:
        root_vel[i] = sk.read_state(
            xpos[i], xipos[i], xmat[i], sensordata[i], subtree_com[i], qvel[i],
            body_ids, parents, vel_adr, root_dof, mass_fraction,
            joint_pos[i], body_pos[i], body_rot[i], body_vel[i], body_angvel[i],
            local_rot[i], local_angvel[i], misc[i],
        )  # fmt: skip


@njit(cache=True)
def observations(
    ids, joint_pos, body_pos, body_rot, body_vel, body_angvel, misc, world_root, out, start
):
    for r, i in enumerate(ids):
        sk.observation(
            joint_pos[i], body_pos[i], body_rot[i], body_vel[i], body_angvel[i],
            misc[i, sk.MISC_HEADING], world_root, out[r], start,
        )  # fmt: skip


@njit(cache=True)
def amp_transitions(
    ids, joint_pos, body_pos, body_rot, body_angvel, local_rot, local_angvel, root_vel,
    rev_angle, rev_rate, misc, local_root,
    spherical, pose_sph_normal, pose_sph_tangent, pose_rev, end_effectors, vel_sph, vel_rev,
    turned, cur, prev, prev_heading, out,
):  # fmt: skip
    """out[r] = (s_t, s_{t−1}) of slot ids[r]; this step's block and heading become the
    previous."""
    for r, i in enumerate(ids):
        h = misc[i, sk.MISC_HEADING]
        sk.amp_state_block(
            joint_pos[i], body_pos[i], body_rot[i], body_angvel[i], local_rot[i],
            local_angvel[i], root_vel[i], rev_angle[i], rev_rate[i], h, local_root,
            spherical, pose_sph_normal, pose_sph_tangent, pose_rev, end_effectors, vel_sph,
            vel_rev, cur,
        )  # fmt: skip
        sk.amp_transition(cur, prev[i], h - prev_heading[i], turned, out[r])
        prev[i] = cur
        prev_heading[i] = h


@njit(cache=True)
def imitation_errors(
    ids, joint_pos, body_rot, body_vel, body_angvel, local_rot, local_angvel, root_vel, misc,
    mass_fraction, joint_weights, end_effectors, rows, offset, errors,
):  # fmt: skip
    for r, i in enumerate(ids):
        sk.imitation_errors(
            joint_pos[i], body_rot[i], body_vel[i], body_angvel[i], local_rot[i],
            local_angvel[i], root_vel[i], misc[i, sk.MISC_HEADING], mass_fraction,
            joint_weights, end_effectors, rows[r], offset[i], errors[r],
        )  # fmt: skip


@njit(cache=True)
def dtw_steps(ids, dtw, samples, k, joint_pos, rows, offset, aligned, cost):
    """Step k[r]'s pose samples into slot ids[r]'s running DTW (dtw[i]: its frontier row
    and column, step_kernel.dtw_append); cost[r] = its frame cost."""
    for r, i in enumerate(ids):
        cost[r] = sk.dtw_append(
            dtw[i, 0], dtw[i, 1], samples[i, 0], samples[i, 1], k[r], joint_pos[i], rows[r],
            offset[i],
        )  # fmt: skip
        aligned[i] += cost[r]
