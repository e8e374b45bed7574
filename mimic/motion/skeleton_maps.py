"""Which source joints drive which humanoid3d joints: built-in maps, YAML maps, auto choice.

A map sends each humanoid joint to a chain of source joints, parent to child: the humanoid
joint sits where the chain's first joint sits and turns as its last one turns, so a 3-joint
spine folds into the chest. Source joints no chain names (clavicles, toes, fingers) still
turn their descendants. Names match with any "namespace:" prefix dropped (mixamorig:Hips).
"""

import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from mimic.characters.skeleton import load_skeleton
from mimic.motion.bvh import Bvh, BvhFormatError

HUMANOID_JOINTS = (
    "root",
    "chest",
    "neck",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
)
OPTIONAL = ("right_wrist", "left_wrist")  # fixed joints: only the report compares them
REQUIRED = tuple(j for j in HUMANOID_JOINTS if j not in OPTIONAL)


@dataclass(frozen=True)
class JointMap:
    name: str
    chains: dict[str, tuple[str, ...]]  # humanoid joint -> source joints, parent to child
    names: frozenset[str] = frozenset()  # the skeleton's joints, for picking a map by names


def _limbs(upleg: str, leg: str, foot: str, arm: str, forearm: str, hand: str | None) -> dict:
    out = {}
    for side, prefix in (("right", "Right"), ("left", "Left")):
        out[f"{side}_hip"] = (prefix + upleg,)
        out[f"{side}_knee"] = (prefix + leg,)
        out[f"{side}_ankle"] = (prefix + foot,)
        out[f"{side}_shoulder"] = (prefix + arm,)
        out[f"{side}_elbow"] = (prefix + forearm,)
        if hand:
            out[f"{side}_wrist"] = (prefix + hand,)
    return out


def _both(*names: str) -> set[str]:
    return {f"{side}{n}" for side in ("Left", "Right") for n in names}


# CMU's BVH conversions (31 joints): LHipJoint/RHipJoint carry the hips out from the pelvis.
CMU = JointMap(
    "cmu",
    {
        "root": ("Hips",),
        "chest": ("LowerBack", "Spine", "Spine1"),
        "neck": ("Neck", "Neck1", "Head"),
        **_limbs("UpLeg", "Leg", "Foot", "Arm", "ForeArm", "Hand"),
    },
    frozenset(
        {"Hips", "LHipJoint", "RHipJoint", "LowerBack", "Spine", "Spine1", "Neck", "Neck1"}
        | {"Head", "LThumb", "RThumb"}
        | _both("UpLeg", "Leg", "Foot", "ToeBase", "Shoulder", "Arm", "ForeArm", "Hand")
        | _both("FingerBase", "HandIndex1")
    ),
)
_MIXAMO_TRUNK = {
    "root": ("Hips",),
    "chest": ("Spine", "Spine1", "Spine2"),
    "neck": ("Neck", "Head"),
    **_limbs("UpLeg", "Leg", "Foot", "Arm", "ForeArm", "Hand"),
}
_ARM_LEG = _both("UpLeg", "Leg", "Foot", "Shoulder", "Arm", "ForeArm", "Hand")
MIXAMO = JointMap(
    "mixamo",
    _MIXAMO_TRUNK,
    frozenset(
        {"Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End"}
        | _ARM_LEG
        | _both("ToeBase", "Toe_End")
        | _both(
            *(f"Hand{f}{k}" for f in ("Thumb", "Index", "Middle", "Ring", "Pinky") for k in "1234")
        )
    ),
)
# Ubisoft La Forge's LAFAN1 (22 joints): Mixamo's trunk names, toes called Toe.
LAFAN1 = JointMap(
    "lafan1",
    _MIXAMO_TRUNK,
    frozenset({"Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"} | _ARM_LEG | _both("Toe")),
)
# humanoid3d's own names, as `mimic motion export --format bvh` writes them (wrists are the
# elbows' End Sites there).
HUMANOID = JointMap(
    "humanoid",
    {j: (j,) for j in HUMANOID_JOINTS if not j.endswith("wrist")},
    frozenset(j for j in HUMANOID_JOINTS if not j.endswith("wrist")),
)
BUILT_IN = {m.name: m for m in (CMU, MIXAMO, LAFAN1, HUMANOID)}


def load_map(path: str | os.PathLike) -> JointMap:
    """A YAML mapping `humanoid_joint: SourceJoint` or `humanoid_joint: [Src1, Src2, ...]`."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise BvhFormatError(f"{path}: cannot read joint map ({e})") from None
    except yaml.YAMLError as e:
        raise BvhFormatError(f"{path}: not YAML ({e})") from None
    if not isinstance(doc, dict):
        raise BvhFormatError(f"{path}: a joint map is a mapping humanoid joint -> source joint(s)")
    chains = {}
    for key, value in doc.items():
        if key not in HUMANOID_JOINTS:
            raise BvhFormatError(
                f"{path}: {key!r} is not a humanoid joint (known: {', '.join(HUMANOID_JOINTS)})"
            )
        chain = (value,) if isinstance(value, str) else value
        if (
            not isinstance(chain, list | tuple)
            or not chain
            or not all(isinstance(v, str) for v in chain)
        ):
            raise BvhFormatError(f"{path}: {key}: expected a joint name or a list of them")
        chains[key] = tuple(chain)
    return JointMap(path.stem, chains)


def _short(name: str) -> str:
    return name.rsplit(":", 1)[-1]


def _lookup(bvh: Bvh) -> dict[str, int]:
    """Source joint name -> index, under both the full and the prefix-free name."""
    table = {_short(n): i for i, n in enumerate(bvh.names)}
    table.update({n: i for i, n in enumerate(bvh.names)})
    return table


def _is_below(bvh: Bvh, child: int, ancestor: int) -> bool:
    while child >= 0:
        child = bvh.joints[child].parent
        if child == ancestor:
            return True
    return False


def resolve(joint_map: JointMap, bvh: Bvh) -> dict[str, tuple[int, ...]]:
    """Humanoid joint -> source joint indices; a joint the map cannot place is an error."""
    table = _lookup(bvh)
    where = f"{bvh.path}: joint map {joint_map.name!r}"
    missing = [j for j in REQUIRED if j not in joint_map.chains]
    if missing:
        raise BvhFormatError(f"{where}: no source joint for {', '.join(missing)}")
    out: dict[str, tuple[int, ...]] = {}
    for h, chain in joint_map.chains.items():
        absent = [n for n in chain if n not in table]
        if absent:
            raise BvhFormatError(
                f"{where}: {h} needs source joint {absent[0]!r}, which the file lacks "
                f"(it has {', '.join(bvh.names[:12])}{', ...' if len(bvh.names) > 12 else ''})"
            )
        out[h] = tuple(table[n] for n in chain)
    for h, ids in out.items():
        for a, b in zip(ids, ids[1:], strict=False):
            if not _is_below(bvh, b, a):
                j = bvh.joints[b]
                raise BvhFormatError(
                    f"{bvh.path}: line {j.line} (JOINT {j.name}): in {h}'s chain after "
                    f"{bvh.names[a]}, but not below it: the map cannot place it"
                )
        parent = _mapped_parent(h, out)
        if parent is not None and not _is_below(bvh, ids[0], out[parent][-1]):
            j = bvh.joints[ids[0]]
            raise BvhFormatError(
                f"{bvh.path}: line {j.line} (JOINT {j.name}): mapped to {h}, but not below "
                f"{parent}'s {bvh.names[out[parent][-1]]}: the map cannot place it"
            )
    return out


def _mapped_parent(h: str, mapped: dict) -> str | None:
    sk = load_skeleton("humanoid3d")
    p = sk.joint(h).parent
    while p >= 0 and sk.joints[p].name not in mapped:
        p = sk.joints[p].parent
    return sk.joints[p].name if p >= 0 else None


def choose_map(spec: str, bvh: Bvh) -> JointMap:
    """`spec`: a built-in name, `auto` (the built-in whose names the file shares most), or a
    path to a YAML map."""
    if spec in BUILT_IN:
        return BUILT_IN[spec]
    if spec != "auto":
        return load_map(spec)
    table = _lookup(bvh)
    fits = [m for m in BUILT_IN.values() if all(n in table for c in m.chains.values() for n in c)]
    if not fits:
        raise BvhFormatError(
            f"{bvh.path}: --skeleton auto: no built-in map ({', '.join(BUILT_IN)}) finds all its "
            f"joints among {', '.join(bvh.names[:12])}...; give a YAML map"
        )
    # most names shared; on a tie, the skeleton with fewer names the file lacks
    return max(fits, key=lambda m: (len(m.names & table.keys()), -len(m.names)))
