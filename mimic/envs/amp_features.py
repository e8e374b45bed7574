"""AMP discriminator features: 226 numbers per transition (s_t, s_{t−1})
(docs/deepmimic-reference.md §8).

Per state, a pose block (71) and a velocity block (42), built in the heading frame H_t of the
*current* state for both states of the transition:
  pose: root height (1), root normal R·ŷ (3), root tangent R·x̂ (3) (R world, or H_t·R with
        `local_root`), per joint 1..14: spherical = local normal and tangent (6), revolute =
        angle (1), fixed = nothing; then H_t·(end-effector body centre − root) (4 × 3)
  vel:  root linear and angular velocity (3 + 3; world, or H_t-rotated with `local_root`),
        per joint: spherical = child-frame angular velocity (3) + a zero pad (1),
        revolute = rate (1)
Transition: [pose(t), pose(t−1), vel(t), vel(t−1)].

The same features come from three sources: the simulated state (`amp_inputs_from_state`),
the clip alone (`expert_amp_observations`), and policy observations with a world-frame root
(`amp_features_from_observations`, the φ(observation) the thesis lists as future work).
"""

from dataclasses import dataclass, fields

import numpy as np

from mimic.characters.skeleton import Skeleton
from mimic.envs import observation as obs_layout
from mimic.envs.character_state import (
    CharacterState,
    heading,
    heading_matrix,
    heading_rotate,
    local_angular_velocities,
    local_rotations,
    parent_indices,
    state_from_clip,
)
from mimic.motion import Motion

POSE_BLOCK = 71
VEL_BLOCK = 42
TRANSITION_SIZE = 2 * (POSE_BLOCK + VEL_BLOCK)  # 226


@dataclass(frozen=True)
class AmpInputs:
    """What the features are made of, world frame, any leading batch dims."""

    root_height: np.ndarray  # (...)
    root_rot: np.ndarray  # (..., 3, 3)
    local_rot: np.ndarray  # (..., J−1, 3, 3) joints 1..J−1
    revolute_angle: np.ndarray  # (..., R)
    end_effectors: np.ndarray  # (..., E, 3) end-effector body centre − root joint origin
    root_vel: np.ndarray  # (..., 3)
    root_angvel: np.ndarray  # (..., 3)
    local_angvel: np.ndarray  # (..., J−1, 3)
    revolute_rate: np.ndarray  # (..., R)

    def take(self, index) -> "AmpInputs":
        return AmpInputs(*(getattr(self, f.name)[index] for f in fields(self)))


class AmpLayout:
    """Where each joint's numbers go in the pose and velocity blocks."""

    def __init__(self, skeleton: Skeleton):
        self.skeleton = skeleton
        self.parents = parent_indices(skeleton)
        self.end_effectors = np.array(skeleton.end_effectors)
        joints = skeleton.joints[1:]
        self.spherical = np.array([k for k, j in enumerate(joints) if j.type == "spherical"])
        self.revolute = np.array([k for k, j in enumerate(joints) if j.type == "revolute"])
        pose_sph, pose_rev, vel_sph, vel_rev = [], [], [], []
        p, v = 7, 6
        for j in joints:
            if j.type == "spherical":
                pose_sph.append(range(p, p + 6))  # normal 3, tangent 3
                vel_sph.append(range(v, v + 3))  # v + 3 is the zero pad
                p, v = p + 6, v + 4
            elif j.type == "revolute":
                pose_rev.append(p)
                vel_rev.append(v)
                p, v = p + 1, v + 1
        self.pose_sph_normal = np.array(pose_sph)[:, :3]
        self.pose_sph_tangent = np.array(pose_sph)[:, 3:]
        self.pose_rev = np.array(pose_rev)
        self.vel_sph = np.array(vel_sph)
        self.vel_rev = np.array(vel_rev)
        self.pose_ee = np.arange(p, p + 3 * len(self.end_effectors))
        if self.pose_ee[-1] + 1 != POSE_BLOCK or v != VEL_BLOCK:
            raise ValueError(f"skeleton {skeleton.name} does not give the 71 + 42 AMP layout")


def amp_inputs_from_state(state: CharacterState, layout: AmpLayout) -> AmpInputs:
    ee = state.body_pos[..., layout.end_effectors, :] - state.root_pos[..., None, :]
    return AmpInputs(
        root_height=state.root_pos[..., 1],
        root_rot=state.root_rot,
        local_rot=state.local_rot,
        revolute_angle=state.revolute_angle,
        end_effectors=ee,
        root_vel=state.root_vel,
        root_angvel=state.body_angvel[..., 0, :],
        local_angvel=state.local_angvel,
        revolute_rate=state.revolute_rate,
    )


def _pose_block(x: AmpInputs, ht: np.ndarray, layout: AmpLayout, local_root: bool) -> np.ndarray:
    """ht = H_tᵀ (..., 3, 3), so that v @ ht = H_t·v for row vectors."""
    lead = np.shape(x.root_height)
    out = np.empty(lead + (POSE_BLOCK,))
    root_rot = np.swapaxes(ht, -1, -2) @ x.root_rot if local_root else x.root_rot
    out[..., 0] = x.root_height
    out[..., 1:4] = root_rot[..., :, 1]
    out[..., 4:7] = root_rot[..., :, 0]
    sph = x.local_rot[..., layout.spherical, :, :]
    out[..., layout.pose_sph_normal] = sph[..., :, 1]
    out[..., layout.pose_sph_tangent] = sph[..., :, 0]
    out[..., layout.pose_rev] = x.revolute_angle
    out[..., layout.pose_ee] = (x.end_effectors @ ht).reshape(lead + (-1,))
    return out


def _vel_block(x: AmpInputs, ht: np.ndarray, layout: AmpLayout, local_root: bool) -> np.ndarray:
    lead = np.shape(x.root_height)
    out = np.zeros(lead + (VEL_BLOCK,))
    if local_root:
        out[..., 0:3] = (x.root_vel[..., None, :] @ ht)[..., 0, :]
        out[..., 3:6] = (x.root_angvel[..., None, :] @ ht)[..., 0, :]
    else:
        out[..., 0:3] = x.root_vel
        out[..., 3:6] = x.root_angvel
    out[..., layout.vel_sph] = x.local_angvel[..., layout.spherical, :]
    out[..., layout.vel_rev] = x.revolute_rate
    return out


def amp_transition_features(
    current: AmpInputs, previous: AmpInputs, layout: AmpLayout, local_root: bool = False
) -> np.ndarray:
    """(..., 226): [pose(t), pose(t−1), vel(t), vel(t−1)], all in the heading frame of t."""
    ht = np.swapaxes(heading_matrix(heading(current.root_rot)), -1, -2)
    return np.concatenate(
        [
            _pose_block(current, ht, layout, local_root),
            _pose_block(previous, ht, layout, local_root),
            _vel_block(current, ht, layout, local_root),
            _vel_block(previous, ht, layout, local_root),
        ],
        axis=-1,
    )


def expert_amp_observations(
    motion: Motion,
    n: int,
    rng: np.random.Generator,
    control_dt: float = 1.0 / 30.0,
    local_root: bool = False,
) -> np.ndarray:
    """(n, 226) expert transitions from the clip alone: t ~ U[0, T], previous time t − dt
    (wrapping for cyclic clips, clamped for acyclic ones), raw clip frames, ground at 0."""
    layout = AmpLayout(motion.skeleton)
    t = rng.uniform(0.0, motion.duration, size=n)
    return amp_features_at_times(motion, t, layout, control_dt, local_root)


@dataclass(frozen=True)
class ExpertTransitions:
    """AMP's expert data: transitions of a clip one control period apart, t ~ U[0, T], with
    the root convention of the env they are compared with (mimic.envs.HumanoidAMPEnv)."""

    motion: Motion
    control_dt: float
    local_root: bool
    size = TRANSITION_SIZE

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        x = expert_amp_observations(self.motion, n, rng, self.control_dt, self.local_root)
        return np.asarray(x, dtype=np.float32)


def amp_features_at_times(
    motion: Motion,
    times: np.ndarray,
    layout: AmpLayout,
    control_dt: float = 1.0 / 30.0,
    local_root: bool = False,
) -> np.ndarray:
    """Expert transition features (len(times), 226) at the given clip times."""
    both = np.concatenate([times, times - control_dt])
    state = state_from_clip(motion.skeleton, motion.sample_pose(both), motion.sample_velocity(both))
    x = amp_inputs_from_state(state, layout)
    n = len(times)
    return amp_transition_features(x.take(slice(0, n)), x.take(slice(n, None)), layout, local_root)


def amp_inputs_from_observations(obs: np.ndarray, layout: AmpLayout, phase: bool) -> AmpInputs:
    """AmpInputs from policy observations (..., 226/227) whose root body is in the world
    frame (the imitate and AMP envs). Root body rotation R_0 is world; H = heading(R_0)
    un-rotates the other bodies; the root joint moves as v_0 − ω_0 × (c_0 − p_0)."""
    o = obs_layout.unpack_observation(obs, phase)
    normal, tangent = o["normal"], o["tangent"]
    rot = np.stack([tangent, normal, np.cross(tangent, normal)], axis=-1)  # columns x, y, z
    h = np.asarray(heading(rot[..., 0, :, :]))
    h_inv = heading_matrix(-h)[..., None, :, :]
    world_rot = np.concatenate([rot[..., :1, :, :], h_inv @ rot[..., 1:, :, :]], axis=-3)
    angvel = o["angvel"].copy()
    angvel[..., 1:, :] = heading_rotate(angvel[..., 1:, :], -h[..., None])
    pos = heading_rotate(o["pos"], -h[..., None])  # body centre − root joint, world
    local_rot = local_rotations(world_rot, layout.parents)
    local_w = local_angular_velocities(world_rot, angvel, layout.parents)
    rev_rot = local_rot[..., layout.revolute, :, :]
    return AmpInputs(
        root_height=o["root_height"],
        root_rot=world_rot[..., 0, :, :],
        local_rot=local_rot,
        revolute_angle=np.arctan2(rev_rot[..., 1, 0], rev_rot[..., 0, 0]),
        end_effectors=pos[..., layout.end_effectors, :],
        root_vel=o["vel"][..., 0, :] - np.cross(angvel[..., 0, :], pos[..., 0, :]),
        root_angvel=angvel[..., 0, :],
        local_angvel=local_w,
        revolute_rate=local_w[..., layout.revolute, 2],
    )


def amp_features_from_observations(
    obs: np.ndarray, prev_obs: np.ndarray, skeleton: Skeleton, phase: bool
) -> np.ndarray:
    """φ(o_t, o_{t−1}) (..., 226): the env's `amp_obs` rebuilt from two consecutive policy
    observations of the imitate (phase=True) or AMP (phase=False) env."""
    layout = AmpLayout(skeleton)
    cur = amp_inputs_from_observations(obs, layout, phase)
    prev = amp_inputs_from_observations(prev_obs, layout, phase)
    return amp_transition_features(cur, prev, layout, local_root=False)
