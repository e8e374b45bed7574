"""The feet and the ground: foot heights, contacts, skate, and the clean-up of a retargeted clip.

Feet are humanoid3d's foot boxes (8 corners each, from forward kinematics). A foot is in
contact while its lowest corner is within CONTACT_HEIGHT of the ground and its ankle moves
slower than CONTACT_SPEED horizontally. Skate is the ankle's horizontal travel per frame while
the foot stays in contact. The clean-up puts the feet on the ground (the clip shifted so that
its low feet touch y = 0), pins each contact (the ankle held at the contact's mean place by
two-bone leg IK, the foot's rotation kept) and lifts any frame still below the ground.
"""

from dataclasses import dataclass

import numpy as np

from mimic import quat
from mimic.characters.kinematics import forward_kinematics
from mimic.characters.skeleton import Skeleton
from mimic.motion.retarget import shortest_arc

FEET = ("right", "left")
CONTACT_HEIGHT = 0.03  # m
CONTACT_SPEED = 0.4  # m/s
GROUND_PERCENTILE = 5  # the ground is where the feet are in their lowest 5% of frames
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class FootFacts:
    lowest: np.ndarray  # (N, 2) lowest corner height of each foot (m)
    contact: np.ndarray  # (N, 2) bool
    skate_cm: np.ndarray  # (K,) ankle travel per frame over contact frame pairs (cm)

    @property
    def penetration_cm(self) -> float:
        return float(max(0.0, -self.lowest.min()) * 100.0)


def _corners(sk: Skeleton) -> np.ndarray:
    box = sk.bodies[sk.joint("right_ankle").id]
    half = 0.5 * np.array(box.params)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    return np.array(box.attach) + signs * half  # (8, 3) in the ankle frame


def foot_facts(sk: Skeleton, poses: np.ndarray, dt: float) -> FootFacts:
    pos, rot = forward_kinematics(sk, poses)
    ankles = [sk.joint(f"{side}_ankle").id for side in FEET]
    corners = pos[:, ankles, None] + quat.rotate(rot[:, ankles, None], _corners(sk))
    lowest = corners[..., 1].min(axis=-1)
    flat = pos[:, ankles][..., [0, 2]]  # (N, 2, 2) horizontal ankle positions
    speed = np.linalg.norm(np.gradient(flat, dt, axis=0), axis=-1)
    contact = (lowest < CONTACT_HEIGHT) & (speed < CONTACT_SPEED)
    step = np.linalg.norm(np.diff(flat, axis=0), axis=-1)
    both = contact[1:] & contact[:-1]
    return FootFacts(lowest, contact, step[both] * 100.0)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True of length >= 2."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= 2]


def _leg_ik(sk: Skeleton, poses: np.ndarray, frames: slice, side: str, target: np.ndarray):
    """Put the ankle of `side` at `target` (F, 3) in `frames`: the knee angle from the
    hip-target distance (law of cosines), then the hip turned onto the target."""
    hip, knee, ankle = (sk.joint(f"{side}_{j}") for j in ("hip", "knee", "ankle"))
    pos, rot = forward_kinematics(sk, poses[frames])
    a, b = np.linalg.norm(knee.offset), np.linalg.norm(ankle.offset)
    reach = target - pos[:, hip.id]
    d = np.clip(np.linalg.norm(reach, axis=-1), abs(a - b) + 1e-6, a + b - 1e-6)
    inner = np.arccos(np.clip((a * a + b * b - d * d) / (2 * a * b), -1.0, 1.0))
    theta = -(np.pi - inner)  # humanoid3d's knee bends at negative angles
    knee_q = quat.about_axis(_Z, theta)
    leg = quat.rotate(rot[:, hip.id], np.array(knee.offset) + quat.rotate(knee_q, ankle.offset))
    hip_rot = quat.multiply(shortest_arc(leg, reach), rot[:, hip.id])
    foot_rot = rot[:, ankle.id]
    o = hip.pose_offset
    poses[frames, o : o + 4] = quat.multiply(quat.conjugate(rot[:, hip.parent]), hip_rot)
    poses[frames, knee.pose_offset] = theta
    o = ankle.pose_offset
    poses[frames, o : o + 4] = quat.multiply(
        quat.conjugate(quat.multiply(hip_rot, knee_q)), foot_rot
    )


def clean_feet(sk: Skeleton, poses: np.ndarray, dt: float) -> np.ndarray:
    """Ground, pinned contacts, no penetration (see the module doc)."""
    poses = poses.copy()
    facts = foot_facts(sk, poses, dt)
    poses[:, 1] -= np.percentile(facts.lowest.min(axis=1), GROUND_PERCENTILE)
    facts = foot_facts(sk, poses, dt)
    pos, _ = forward_kinematics(sk, poses)
    for k, side in enumerate(FEET):
        ankle = sk.joint(f"{side}_ankle").id
        for start, end in _runs(facts.contact[:, k]):
            target = pos[start:end, ankle].copy()
            target[:, [0, 2]] = target[:, [0, 2]].mean(axis=0)  # heights stay the clip's
            _leg_ik(sk, poses, slice(start, end), side, target)
    lowest = foot_facts(sk, poses, dt).lowest.min(axis=1)
    poses[:, 1] += np.maximum(0.0, -lowest)
    return poses
