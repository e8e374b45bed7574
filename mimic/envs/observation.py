"""The policy observation of DeepMimic/AMP as a pure function of the state
(docs/deepmimic-reference.md §6).

Layout: [phase (1), only with phase input] + [root height (1)]
+ J × [pos (3), normal (3), tangent (3)] + J × [vel (3), angvel (3)], J = 15 bodies in joint
order. pos = H·(body centre − root joint origin); normal = R·ŷ, tangent = R·x̂ of H·R_body;
vel and angvel H-rotated. With `world_root` (DeepMimic's RecordWorldRootRot) the root body's
rotation and velocities stay in the world frame. Ground is the plane y = 0.
"""

import numpy as np

from mimic.envs.character_state import CharacterState

NUM_BODIES = 15
POSE_SIZE = 1 + 9 * NUM_BODIES  # 136
SIZE = POSE_SIZE + 6 * NUM_BODIES  # 226

# Box bounds by meaning; observations are clipped into them. A body centre is < 1.1 m from the
# root joint of the rigid tree; valid episodes keep every velocity component <= 100 (times √3
# after a rotation); the root can fall through the ground by at most its penetration.
POSITION_BOUND = 2.0
HEIGHT_BOUNDS = (-1.0, 1000.0)
VELOCITY_BOUND = 1000.0


def observation_size(phase: bool) -> int:
    return SIZE + int(phase)


def observation_bounds(phase: bool) -> tuple[np.ndarray, np.ndarray]:
    per_body_pose = np.r_[np.full(3, POSITION_BOUND), np.ones(6)]
    high = np.r_[
        HEIGHT_BOUNDS[1],
        np.tile(per_body_pose, NUM_BODIES),
        np.full(6 * NUM_BODIES, VELOCITY_BOUND),
    ]
    low = -high
    low[0] = HEIGHT_BOUNDS[0]
    if phase:
        low, high = np.r_[0.0, low], np.r_[1.0, high]
    return low, high


def policy_observation(
    state: CharacterState, phase: float | None = None, world_root: bool = True
) -> np.ndarray:
    """(226,), or (227,) with the phase first, of one state; float64."""
    ht = state.heading_t  # v @ Hᵀ = H·v
    rot = state.body_rot  # (J, 3, 3); column k = local axis k in the world
    # One heading rotation for everything H-rotated: positions, the y and x axes of every
    # body, linear and angular velocities -> (5, J, 3).
    local = (
        np.concatenate(
            [
                state.body_pos - state.root_pos,
                rot[:, :, 1],
                rot[:, :, 0],
                state.body_vel,
                state.body_angvel,
            ]
        )
        @ ht
    ).reshape(5, NUM_BODIES, 3)
    if world_root:
        local[1:, 0] = rot[0, :, 1], rot[0, :, 0], state.body_vel[0], state.body_angvel[0]
    start = int(phase is not None)
    out = np.empty(SIZE + start)
    if start:
        out[0] = phase
    out[start] = state.root_pos[1]
    out[start + 1 : start + POSE_SIZE] = local[:3].transpose(1, 0, 2).ravel()  # pos, n, t
    out[start + POSE_SIZE :] = local[3:].transpose(1, 0, 2).ravel()  # vel, angvel
    return out


def unpack_observation(obs: np.ndarray, phase: bool) -> dict[str, np.ndarray]:
    """Named views of observations (..., 226/227): root_height (...), pos, normal, tangent,
    vel, angvel (..., J, 3)."""
    o = np.asarray(obs, dtype=float)[..., int(phase) :]
    pose = o[..., 1:POSE_SIZE].reshape(o.shape[:-1] + (NUM_BODIES, 9))
    vel = o[..., POSE_SIZE:SIZE].reshape(o.shape[:-1] + (NUM_BODIES, 6))
    return {
        "root_height": o[..., 0],
        "pos": pose[..., 0:3],
        "normal": pose[..., 3:6],
        "tangent": pose[..., 6:9],
        "vel": vel[..., 0:3],
        "angvel": vel[..., 3:6],
    }
