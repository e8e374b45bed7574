"""The quality numbers of one BVH import (the report beside the imported clip).

- position error: each mapped joint of the final clip against its source joint, both relative
  to their root, the source scaled by leg length (m). Root and chest are left out: where the
  trunk joints sit is a convention of each skeleton, not part of the motion.
- foot skate at contact (cm per frame) and ground penetration (cm), before and after clean-up.
- hinge residual: the part of each knee/elbow rotation not about its hinge axis (deg).
- middle hinge: the largest |b| of R = Rx(a)·Ry(b)·Rz(c) over the spherical joints (deg);
  mimic.characters.euler's decomposition is singular at 90°.
"""

import numpy as np

from mimic.characters import euler
from mimic.characters.kinematics import forward_kinematics
from mimic.characters.skeleton import Skeleton
from mimic.motion.ground_contact import FootFacts

NOT_COMPARED = ("root", "chest")


def _stats(values: np.ndarray, digits: int = 4) -> dict[str, float]:
    if values.size == 0:
        return {"mean": 0.0, "max": 0.0}
    return {"mean": round(float(values.mean()), digits), "max": round(float(values.max()), digits)}


def position_error(sk: Skeleton, poses: np.ndarray, source: dict[str, np.ndarray]) -> dict:
    """`poses` (N, 43) and the source anchors (N, 3) at the same instants."""
    pos, _ = forward_kinematics(sk, poses)
    root = pos[:, 0]
    per_joint = {}
    for name, src in source.items():
        if name in NOT_COMPARED:
            continue
        ours = pos[:, sk.joint(name).id] - root
        per_joint[name] = np.linalg.norm(ours - (src - source["root"]), axis=-1)
    every = np.concatenate(list(per_joint.values()))
    return {**_stats(every), "per_joint": {k: _stats(v) for k, v in per_joint.items()}}


def foot_summary(facts: FootFacts) -> dict:
    return {
        "skate_cm_per_frame": _stats(facts.skate_cm, 3),
        "contact_frames": {
            "right": int(facts.contact[:, 0].sum()),
            "left": int(facts.contact[:, 1].sum()),
        },
        "penetration_cm": round(facts.penetration_cm, 3),
        "frames_below_ground": int((facts.lowest.min(axis=1) < -1e-6).sum()),
    }


def hinge_residual(residual: dict[str, np.ndarray]) -> dict:
    return {name: _stats(np.degrees(r), 3) for name, r in residual.items()}


def middle_hinge(sk: Skeleton, poses: np.ndarray) -> dict:
    best = {"deg": 0.0, "joint": None, "frame": None}
    for j in sk.joints:
        if j.type != "spherical":
            continue
        b = np.abs(euler.quat_to_xyz(poses[:, j.pose_offset : j.pose_offset + 4])[:, 1])
        f = int(np.argmax(b))
        if np.degrees(b[f]) > best["deg"]:
            best = {"deg": round(float(np.degrees(b[f])), 3), "joint": j.name, "frame": f}
    return best
