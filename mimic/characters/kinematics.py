"""Forward kinematics of a skeleton in the clip's own y-up frame, in numpy (no MuJoCo).

Joint j's world rotation is R_parent · R_local(j) and its origin p_parent + R_parent · offset_j.
Used where MuJoCo is not loaded (the API's 3D motion viewer) and as the independent check of
Character.joint_positions.
"""

import numpy as np

from mimic import quat
from mimic.characters.skeleton import Skeleton

_Z = np.array([0.0, 0.0, 1.0])


def forward_kinematics(skeleton: Skeleton, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins (..., J, 3) and world rotations (..., J, 4) of poses (..., 43)."""
    pose = np.asarray(pose, dtype=float)
    lead = pose.shape[:-1]
    pos = np.zeros(lead + (skeleton.num_joints, 3))
    rot = np.zeros(lead + (skeleton.num_joints, 4))
    for j in skeleton.joints:
        o = j.pose_offset
        if j.type == "none":
            pos[..., j.id, :] = pose[..., o : o + 3]
            rot[..., j.id, :] = quat.normalize(pose[..., o + 3 : o + 7])
            continue
        if j.type == "spherical":
            local = quat.normalize(pose[..., o : o + 4])
        elif j.type == "revolute":
            local = quat.about_axis(_Z, pose[..., o])
        else:  # fixed
            local = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), lead + (4,))
        parent_rot = rot[..., j.parent, :]
        pos[..., j.id, :] = pos[..., j.parent, :] + quat.rotate(parent_rot, np.asarray(j.offset))
        rot[..., j.id, :] = quat.multiply(parent_rot, local)
    return pos, rot
