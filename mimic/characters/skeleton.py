"""The character file's numbers: kinematic tree, bodies, PD gains, and the pose-vector layout.

Reads DeepMimic's `characters/<name>.txt` and the PD gains of `controllers/<name>_ctrl.txt`
(the three humanoid controller files carry identical gains). Pure data, no MuJoCo.

Pose vector (DeepMimic's KinTree): root = position 3 + quaternion 4, spherical = quaternion 4
(w, x, y, z, local to the parent), revolute = angle 1, fixed = nothing. The velocity vector has
the same slots: root = linear 3 + angular 3 (world) + 1 pad, spherical = local angular
velocity 3 + 1 pad, revolute = rate 1.
"""

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).parent / "data"

PARAM_SIZE = {"none": 7, "spherical": 4, "revolute": 1, "fixed": 0}


@dataclass(frozen=True)
class Joint:
    id: int
    name: str
    type: str  # "none" (the free root), "spherical", "revolute", "fixed"
    parent: int
    offset: tuple[float, float, float]  # joint origin in the parent joint's frame (m)
    lim_low: tuple[float, ...]
    lim_high: tuple[float, ...]
    torque_limit: float  # N·m; inf where the file gives none
    is_end_effector: bool
    diff_weight: float
    kp: float
    kd: float
    pose_offset: int  # index of this joint's first slot in the 43-slot pose/velocity vector


@dataclass(frozen=True)
class Body:
    id: int  # one rigid body per joint: body i hangs on joint i
    name: str
    shape: str  # "sphere" | "capsule" | "box"
    params: tuple[float, float, float]  # sphere: diameter; capsule: diameter, segment; box: edges
    mass: float
    attach: tuple[float, float, float]  # shape centre (= COM) in the joint frame
    enable_fall_contact: bool
    color: tuple[float, float, float, float]

    def inertia(self) -> tuple[float, float, float]:
        """Principal inertia as Bullet computes it (capsules by their bounding box)."""
        m = self.mass
        if self.shape == "sphere":
            r = self.params[0] / 2
            i = 0.4 * m * r * r
            return (i, i, i)
        if self.shape == "box":
            x, y, z = self.params
        elif self.shape == "capsule":
            d, seg = self.params[0], self.params[1]
            x, y, z = d, d + seg, d
        else:
            raise ValueError(f"body {self.name}: unknown shape {self.shape!r}")
        return (m / 12 * (y * y + z * z), m / 12 * (x * x + z * z), m / 12 * (x * x + y * y))


@dataclass(frozen=True)
class Skeleton:
    name: str
    joints: tuple[Joint, ...]
    bodies: tuple[Body, ...]
    pose_size: int  # 43 for humanoid3d

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"{self.name} has no joint {name!r}")

    @property
    def end_effectors(self) -> tuple[int, ...]:
        return tuple(j.id for j in self.joints if j.is_end_effector)

    def joint_weights(self) -> np.ndarray:
        """DiffWeight normalised to sum 1 (the reward's per-joint weights)."""
        w = np.array([j.diff_weight for j in self.joints])
        return w / w.sum()

    @property
    def frame_size(self) -> int:
        """Numbers per clip frame: the duration, then the pose vector."""
        return 1 + self.pose_size


def _joint_from(raw: dict, gains: dict[int, tuple[float, float]], offset: int) -> Joint:
    jtype = raw["Type"]
    if jtype not in PARAM_SIZE:
        raise ValueError(f"joint {raw['Name']}: unknown type {jtype!r}")
    n_lim = {"spherical": 3, "revolute": 1}.get(jtype, 0)
    torque = float(raw.get("TorqueLim", np.inf))
    kp, kd = gains.get(raw["ID"], (0.0, 0.0))
    return Joint(
        id=int(raw["ID"]),
        name=raw["Name"],
        type=jtype,
        parent=int(raw["Parent"]),
        offset=(float(raw["AttachX"]), float(raw["AttachY"]), float(raw["AttachZ"])),
        lim_low=tuple(float(raw.get(f"LimLow{i}", 1.0)) for i in range(n_lim)),
        lim_high=tuple(float(raw.get(f"LimHigh{i}", 0.0)) for i in range(n_lim)),
        torque_limit=torque if jtype != "none" else 0.0,
        is_end_effector=bool(raw.get("IsEndEffector", 0)),
        diff_weight=float(raw.get("DiffWeight", 1.0)),
        kp=float(kp),
        kd=float(kd),
        pose_offset=offset,
    )


def _body_from(raw: dict) -> Body:
    return Body(
        id=int(raw["ID"]),
        name=raw["Name"],
        shape=raw["Shape"],
        params=(float(raw["Param0"]), float(raw["Param1"]), float(raw["Param2"])),
        mass=float(raw["Mass"]),
        attach=(float(raw["AttachX"]), float(raw["AttachY"]), float(raw["AttachZ"])),
        enable_fall_contact=bool(raw.get("EnableFallContact", 0)),
        color=tuple(float(raw.get(k, 1.0)) for k in ("ColorR", "ColorG", "ColorB", "ColorA")),
    )


@cache
def load_skeleton(name: str = "humanoid3d") -> Skeleton:
    """Parse `data/<name>.txt` and the PD gains of `data/<name>_ctrl.txt`."""
    char_path = DATA_DIR / f"{name}.txt"
    if not char_path.is_file():
        known = sorted(p.stem for p in DATA_DIR.glob("*.txt") if "_ctrl" not in p.stem)
        raise KeyError(f"unknown character {name!r}; known: {', '.join(known)}")
    char = json.loads(char_path.read_text())
    ctrl = json.loads((DATA_DIR / f"{name}_ctrl.txt").read_text())
    gains = {int(c["ID"]): (c["Kp"], c["Kd"]) for c in ctrl["PDControllers"]}

    joints, offset = [], 0
    for raw in sorted(char["Skeleton"]["Joints"], key=lambda j: j["ID"]):
        joint = _joint_from(raw, gains, offset)
        if joint.parent >= joint.id:
            raise ValueError(f"{char_path}: joint {joint.name} must come after its parent")
        joints.append(joint)
        offset += PARAM_SIZE[joint.type]
    bodies = tuple(_body_from(b) for b in sorted(char["BodyDefs"], key=lambda b: b["ID"]))
    if [b.id for b in bodies] != [j.id for j in joints]:
        raise ValueError(f"{char_path}: expected one body per joint")
    return Skeleton(name=name, joints=tuple(joints), bodies=bodies, pose_size=offset)
