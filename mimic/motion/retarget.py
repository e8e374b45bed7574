"""Retargeting a BVH motion onto humanoid3d: source rotations become humanoid joint rotations.

1. Source forward kinematics: each joint's global rotation G_s(t) and position. In a BVH rest
   pose (every channel zero) every global rotation is the identity, so G_s(t) is already the
   rotation *from the rest pose*; conjugated by C (source axes -> y up) it is a world-frame
   delta D(t) = C·G_s(t)·Cᵀ.
2. Rest alignment A_h: the humanoid rotations that put humanoid3d (from its zero pose) into the
   source's rest pose — the root and chest by two directions (up to the neck, left to
   right), each limb by the shortest turn of its bone onto the source bone, relative to its
   parent's alignment (so the result does not depend on which way the source faces).
3. The humanoid's global rotation is D(t)·A_h for the last joint of h's chain; its local
   rotation is parent-relative, in joint order. Knees and elbows keep only their twist about
   the hinge axis (local z); the rest of their rotation is the reported residual, and the
   child's global rotation is kept (the foot stays as the source's foot).
4. The root follows the source root, scaled by humanoid leg length / source leg length.
"""

from dataclasses import dataclass

import numpy as np

from mimic import quat
from mimic.characters.kinematics import forward_kinematics
from mimic.characters.skeleton import Skeleton
from mimic.motion.bvh import Bvh, BvhFormatError

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
HUMAN_LEG_M = 0.83  # hip to ankle of an adult: what `auto` units aim at
_Y, _Z = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
AXES = {"x": np.eye(3)[0], "y": _Y, "z": _Z}


@dataclass(frozen=True, eq=False)
class Retargeted:
    poses: np.ndarray  # (N, 43) humanoid poses at the source frames
    source_positions: dict[str, np.ndarray]  # humanoid joint -> (N, 3) its source anchor,
    # in the humanoid's y-up frame and scale
    hinge_residual: dict[str, np.ndarray]  # knee/elbow -> (N,) rad of rotation not about z
    scale: float  # humanoid leg / source leg (source units -> humanoid metres)
    units: str
    up: str  # the source's up axis, signed ("+z")


def shortest_arc(u: np.ndarray, v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """Quaternions (..., 4) of the smallest rotations taking directions u onto v; opposite
    directions turn by π about `fallback` (default: some axis perpendicular to u)."""
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    w = 1.0 + np.sum(u * v, axis=-1, keepdims=True)  # (1 + cos θ, sin θ·n) ∝ (cos θ/2, ...)
    axis = np.cross(u, v)
    if fallback is None:
        other = np.where(np.abs(u[..., :1]) < 0.9, np.eye(3)[0], np.eye(3)[1])
        fallback = np.cross(u, other)
    opposite = w < 1e-9
    q = np.concatenate([np.where(opposite, 0.0, w), np.where(opposite, fallback, axis)], axis=-1)
    return quat.normalize(q)


def two_vector_turn(u1, u2, v1, v2) -> np.ndarray:
    """The rotation taking u1 onto v1 and the plane (u1, u2) onto the plane (v1, v2)."""
    q1 = shortest_arc(u1, v1)
    a, b, n = quat.rotate(q1, u2), v2, v1 / np.linalg.norm(v1)
    a, b = a - np.dot(a, n) * n, b - np.dot(b, n) * n  # both now perpendicular to v1
    return quat.multiply(shortest_arc(a, b, fallback=n), q1)


def hinge_twist(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle about local z of rotations q (swing-twist: q = swing·Rz(θ)) and the swing's angle."""
    theta = 2.0 * np.arctan2(q[..., 3], q[..., 0])
    theta = np.arctan2(np.sin(theta), np.cos(theta))  # into (-π, π]
    swing = quat.multiply(q, quat.conjugate(quat.about_axis(_Z, theta)))
    return theta, quat.angle(swing)


def _with_ancestors(bvh: Bvh, ids: set[int]) -> list[int]:
    out = set()
    for i in ids:
        while i >= 0 and i not in out:
            out.add(i)
            i = bvh.joints[i].parent
    return sorted(out)  # file order: parents first


def _source_fk(bvh: Bvh, ids: list[int]) -> tuple[dict, dict, dict]:
    """Global positions (N, 3), rotations (N, 4) and rest positions (3,) of joints `ids`."""
    pos, rot, rest = {}, {}, {}
    for j in ids:
        t, q = bvh.local_transforms(j)
        p = bvh.joints[j].parent
        if p < 0:
            pos[j], rot[j], rest[j] = t, q, bvh.joints[j].offset
        else:
            pos[j] = pos[p] + quat.rotate(rot[p], t)
            rot[j] = quat.multiply(rot[p], q)
            rest[j] = rest[p] + bvh.joints[j].offset
    return pos, rot, rest


def _up_axis(up: str, trunk: np.ndarray) -> tuple[str, np.ndarray]:
    """The source's signed up axis: given, or the axis the trunk (root -> neck) points
    along on average over the motion."""
    if up == "auto":
        mean = trunk.mean(axis=0)
        k = int(np.argmax(np.abs(mean)))
        sign = 1.0 if mean[k] > 0 else -1.0
        return ("+" if sign > 0 else "-") + "xyz"[k], sign * np.eye(3)[k]
    return "+" + up, AXES[up]


def _rest_alignment(sk: Skeleton, rest: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A_h for every humanoid joint but the wrists, from the source rest anchors `rest`."""
    zero, _ = forward_kinematics(sk, _zero_pose(sk))
    hum = {j.name: zero[j.id] for j in sk.joints}

    def trunk(p: dict, joint: str) -> tuple[np.ndarray, np.ndarray]:
        """Up (the joint to the neck) and across (left to right: hips, or shoulders)."""
        side = "hip" if joint == "root" else "shoulder"
        return p["neck"] - p[joint], p[f"right_{side}"] - p[f"left_{side}"]

    align = {j: two_vector_turn(*trunk(hum, j), *trunk(rest, j)) for j in ("root", "chest")}
    for j in sk.joints[1:]:
        if j.name in align or j.type == "fixed":
            continue
        parent = align[sk.joints[j.parent].name]
        child = next((c for c in sk.joints if c.parent == j.id and c.name in rest), None)
        if child is None or j.name not in rest:  # no bone to align: hold the parent's frame
            align[j.name] = parent
            continue
        bone = quat.rotate(quat.conjugate(parent), rest[child.name] - rest[j.name])
        align[j.name] = quat.multiply(parent, shortest_arc(hum[child.name] - hum[j.name], bone))
    return align


def _zero_pose(sk: Skeleton) -> np.ndarray:
    pose = np.zeros(sk.pose_size)
    for j in sk.joints:
        if j.type in ("none", "spherical"):
            pose[j.pose_offset + (3 if j.type == "none" else 0)] = 1.0
    return pose


def _local_poses(sk: Skeleton, target: dict, root_pos: np.ndarray) -> tuple[np.ndarray, dict]:
    """Pose vectors from global rotations `target` (unmapped joints: identity locals)."""
    n = len(root_pos)
    poses = np.zeros((n, sk.pose_size))
    residual, glob = {}, {}
    identity = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), (n, 4))
    for j in sk.joints:
        o = j.pose_offset
        if j.type == "none":
            poses[:, o : o + 3] = root_pos
            poses[:, o + 3 : o + 7] = glob[j.id] = _w_positive(target[j.name])
            continue
        if j.type == "fixed":
            continue
        parent = glob[j.parent]
        want = target.get(j.name)
        local = identity if want is None else quat.multiply(quat.conjugate(parent), want)
        if j.type == "revolute":
            poses[:, o], residual[j.name] = hinge_twist(local)
            local = quat.about_axis(_Z, poses[:, o])
        else:
            local = _w_positive(local)
            poses[:, o : o + 4] = local
        glob[j.id] = quat.multiply(parent, local)
    return poses, residual


def _w_positive(q: np.ndarray) -> np.ndarray:
    return np.where(q[..., :1] < 0.0, -q, q)


def retarget(
    bvh: Bvh, chains: dict[str, tuple[int, ...]], sk: Skeleton, units: str, up: str
) -> Retargeted:
    """`chains` from skeleton_maps.resolve; `units` and `up` a key of UNITS / AXES or "auto"."""
    pos, rot, rest = _source_fk(bvh, _with_ancestors(bvh, {i for c in chains.values() for i in c}))
    anchor = {h: ids[0] for h, ids in chains.items()}
    up_name, up_vec = _up_axis(up, pos[anchor["neck"]] - pos[anchor["root"]])
    c = np.array([1.0, 0.0, 0.0, 0.0]) if up_name == "+y" else shortest_arc(up_vec, _Y, _Z)

    def leg(side: str) -> float:
        hip, knee, ankle = (rest[anchor[f"{side}_{j}"]] for j in ("hip", "knee", "ankle"))
        return float(np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))

    source_leg = 0.5 * (leg("right") + leg("left"))
    if not source_leg > 0.0:
        raise BvhFormatError(f"{bvh.path}: the legs have zero length in the rest pose")
    joint = sk.joint
    scale = (
        np.linalg.norm(joint("right_knee").offset) + np.linalg.norm(joint("right_ankle").offset)
    ) / source_leg
    if units == "auto":
        units = min(UNITS, key=lambda u: abs(np.log(source_leg * UNITS[u] / HUMAN_LEG_M)))

    align = _rest_alignment(sk, {h: quat.rotate(c, rest[a]) for h, a in anchor.items()})
    c_inv = quat.conjugate(c)
    target = {
        h: quat.multiply(quat.multiply(quat.multiply(c, rot[ids[-1]]), c_inv), align[h])
        for h, ids in chains.items()
        if not h.endswith("wrist")
    }
    source = {h: scale * quat.rotate(c, pos[a]) for h, a in anchor.items()}
    poses, residual = _local_poses(sk, target, source["root"])
    return Retargeted(poses, source, residual, float(scale), units, up_name)
