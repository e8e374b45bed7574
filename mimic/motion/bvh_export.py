"""A clip as a BVH file on humanoid3d's skeleton: Y up, metres, ZXY rotation channels.

Joints keep their names and offsets (the skeleton file's); spherical joints and the root get
Z, X, Y rotations (R = Rz·Rx·Ry, degrees), knees and elbows their angle as one Zrotation (their
hinge axis), and each fixed wrist becomes its elbow's End Site. Leaves with no child (neck,
ankles) end through their body's centre. Importing the file with `--skeleton humanoid` gives
the clip back.
"""

import numpy as np

from mimic import quat
from mimic.characters.skeleton import Skeleton
from mimic.motion.bvh import BvhJoint, format_bvh
from mimic.motion.clip import Motion

ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
SPHERICAL_CHANNELS = ROOT_CHANNELS[3:]


def quat_to_zxy(q: np.ndarray) -> np.ndarray:
    """Angles (z, x, y) in radians with R(q) = Rz(z)·Rx(x)·Ry(y)."""
    r = quat.to_matrix(q)
    x = np.arctan2(r[..., 2, 1], np.hypot(r[..., 2, 0], r[..., 2, 2]))  # R21 = sin x
    z = np.arctan2(-r[..., 0, 1], r[..., 1, 1])  # R01 = −sin z·cos x, R11 = cos z·cos x
    y = np.arctan2(-r[..., 2, 0], r[..., 2, 2])  # R20 = −cos x·sin y, R22 = cos x·cos y
    return np.stack([z, x, y], axis=-1)


def _uniform_frames(motion: Motion) -> tuple[float, np.ndarray]:
    """One frame time for all frames (BVH has one): the clip's own, or resampled at its
    shortest frame duration where durations differ."""
    durations = np.diff(motion.frame_times)
    if np.ptp(durations) < 1e-9:
        return float(durations[0]), motion.poses
    dt = float(durations.min())
    times = np.linspace(0.0, motion.duration, round(motion.duration / dt) + 1)
    return motion.duration / (len(times) - 1), motion.sample_pose(times)


def _hierarchy(sk: Skeleton) -> list[int]:
    """Non-fixed joints depth-first (a BVH lists each joint's subtree inside it)."""
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        kids = [c.id for c in sk.joints if c.parent == j and c.type != "fixed"]
        stack.extend(reversed(kids))
    return order


def clip_to_bvh(motion: Motion) -> str:
    sk = motion.skeleton
    frame_time, poses = _uniform_frames(motion)
    order = _hierarchy(sk)
    joints, columns = [], []
    for j_id in order:
        j = sk.joints[j_id]
        o = j.pose_offset
        fixed = [c for c in sk.joints if c.parent == j.id and c.type == "fixed"]
        has_child = any(c.parent == j.id and c.type != "fixed" for c in sk.joints)
        if fixed:
            tip = np.array(fixed[0].offset)
        elif not has_child:
            tip = 2.0 * np.array(sk.bodies[j.id].attach)
        else:
            tip = None
        if j.type == "none":
            channels = ROOT_CHANNELS
            columns += [poses[:, o : o + 3], np.degrees(quat_to_zxy(poses[:, o + 3 : o + 7]))]
        elif j.type == "spherical":
            channels = SPHERICAL_CHANNELS
            columns.append(np.degrees(quat_to_zxy(poses[:, o : o + 4])))
        else:  # revolute: the angle about the joint's z axis
            channels = ("Zrotation",)
            columns.append(np.degrees(poses[:, o : o + 1]))
        parent = order.index(j.parent) if j.parent >= 0 else -1
        joints.append(BvhJoint(j.name, parent, np.array(j.offset), channels, 0, tip))
    return format_bvh(tuple(joints), frame_time, np.concatenate(columns, axis=1))
