"""Retargeting: the shipped walk through a CMU-convention skeleton and back, and a Mixamo
T-pose clip whose humanoid rotations are known by hand."""

import json

import numpy as np
import pytest

from mimic import quat
from mimic.characters import forward_kinematics
from mimic.cli import main
from mimic.motion import load_motion, motion_path

X, Y, Z = np.eye(3)
# design frame = humanoid3d's: x forward, y up, z to the right; metres
CMU_SKELETON = [  # name, parent, offset
    ("Hips", None, (0.0, 0.0, 0.0)),
    ("LHipJoint", "Hips", (0.0, 0.0, 0.0)),
    ("LeftUpLeg", "LHipJoint", (0.0, -0.04, -0.095)),
    ("LeftLeg", "LeftUpLeg", (0.0, -0.46, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -0.45, 0.0)),
    ("LeftToeBase", "LeftFoot", (0.14, -0.04, 0.0)),
    ("RHipJoint", "Hips", (0.0, 0.0, 0.0)),
    ("RightUpLeg", "RHipJoint", (0.0, -0.04, 0.095)),
    ("RightLeg", "RightUpLeg", (0.0, -0.46, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -0.45, 0.0)),
    ("RightToeBase", "RightFoot", (0.14, -0.04, 0.0)),
    ("LowerBack", "Hips", (0.0, 0.01, 0.0)),
    ("Spine", "LowerBack", (0.0, 0.12, 0.0)),
    ("Spine1", "Spine", (0.0, 0.12, 0.0)),
    ("Neck", "Spine1", (0.0, 0.2, 0.0)),
    ("Neck1", "Neck", (0.0, 0.06, 0.0)),
    ("Head", "Neck1", (0.0, 0.06, 0.0)),
    ("LeftShoulder", "Spine1", (0.0, 0.17, -0.03)),
    ("LeftArm", "LeftShoulder", (0.0, 0.02, -0.15)),  # T-pose: arms out along ∓z
    ("LeftForeArm", "LeftArm", (0.0, 0.0, -0.25)),
    ("LeftHand", "LeftForeArm", (0.0, 0.0, -0.235)),
    ("LeftFingerBase", "LeftHand", (0.0, 0.0, -0.08)),
    ("LThumb", "LeftHand", (0.03, 0.0, -0.03)),
    ("RightShoulder", "Spine1", (0.0, 0.17, 0.03)),
    ("RightArm", "RightShoulder", (0.0, 0.02, 0.15)),
    ("RightForeArm", "RightArm", (0.0, 0.0, 0.25)),
    ("RightHand", "RightForeArm", (0.0, 0.0, 0.235)),
    ("RightFingerBase", "RightHand", (0.0, 0.0, 0.08)),
    ("RThumb", "RightHand", (0.03, 0.0, 0.03)),
]
DRIVES = {  # source joint -> the humanoid joint whose global rotation it takes
    "Hips": "root",
    "Spine1": "chest",
    "Head": "neck",
    **{
        f"{S}{a}": f"{s}_{b}"
        for S, s in (("Left", "left"), ("Right", "right"))
        for a, b in (
            ("UpLeg", "hip"),
            ("Leg", "knee"),
            ("Foot", "ankle"),
            ("Arm", "shoulder"),
            ("ForeArm", "elbow"),
            ("Hand", "elbow"),
        )
    },
}
SPREAD = {
    "LowerBack": ("chest", 1 / 3),
    "Spine": ("chest", 2 / 3),
    "Neck": ("neck", 1 / 3),
    "Neck1": ("neck", 2 / 3),
}  # the humanoid's chest and neck split over 3 source joints


def about(axis, deg):
    return quat.about_axis(axis, np.radians(deg))


# humanoid bone (zero pose) -> source rest bone: the arms are raised into the T-pose
REST_TURN = {
    "right_shoulder": about(X, -90),
    "right_elbow": about(X, -90),
    "left_shoulder": about(X, 90),
    "left_elbow": about(X, 90),
}


def euler_zyx_deg(q):
    """(z, y, x) with R = Rz·Ry·Rx: CMU's channel order."""
    r = quat.to_matrix(q)
    y = np.arctan2(-r[..., 2, 0], np.hypot(r[..., 2, 1], r[..., 2, 2]))
    x = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    z = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.degrees(np.stack([z, y, x], axis=-1))


def cmu_walk_bvh(path, fps=60.0):
    """The shipped walk on CMU_SKELETON, written Z-up in centimetres at `fps`."""
    walk = load_motion(motion_path("walk"))
    times = np.linspace(0.0, walk.duration, round(walk.duration * fps) + 1)
    poses = walk.sample_pose(np.minimum(times, walk.duration - 1e-9))  # the end, not a wrap
    _, rot = forward_kinematics(walk.skeleton, poses)
    hum = {j.name: rot[:, j.id] for j in walk.skeleton.joints}
    parent_of = {name: parent for name, parent, _ in CMU_SKELETON}
    glob = {}
    for name, parent, _ in CMU_SKELETON:
        if name in DRIVES:
            h = DRIVES[name]
            glob[name] = quat.multiply(hum[h], quat.conjugate(REST_TURN.get(h, about(X, 0))))
        elif name in SPREAD:
            h, share = SPREAD[name]
            base = hum["root"] if h == "chest" else hum["chest"]
            local = quat.multiply(quat.conjugate(base), hum[h])
            glob[name] = quat.multiply(
                base, quat.from_axis_angle(share * quat.to_axis_angle(local))
            )
        elif name.endswith("ToeBase"):  # toes flex: the humanoid has none, they must not matter
            flex = about(Z, 20 * np.sin(2 * np.pi * times / walk.duration))
            glob[name] = quat.multiply(glob[parent], flex)
        else:
            glob[name] = glob[parent]
    to_z_up = about(X, 90)  # design y (up) -> z, z -> -y
    sk = walk.skeleton
    scale = (0.46 + 0.45) / -(sk.joint("right_knee").offset[1] + sk.joint("right_ankle").offset[1])
    root = 100.0 * quat.rotate(to_z_up, scale * poses[:, :3])
    columns = [root]
    lines = ["HIERARCHY"]
    depth = {}
    for k, (name, parent, offset) in enumerate(CMU_SKELETON):
        d = 0 if parent is None else depth[parent] + 1
        depth[name] = d
        local = (
            glob[name]
            if parent is None
            else quat.multiply(quat.conjugate(glob[parent]), glob[name])
        )
        local = quat.multiply(quat.multiply(to_z_up, local), quat.conjugate(to_z_up))
        columns.append(euler_zyx_deg(local))
        off = 100.0 * quat.rotate(to_z_up, np.array(offset))
        pad = "  " * d
        lines += [
            f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}",
            f"{pad}{{",
            f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}",
        ]
        pos = "Xposition Yposition Zposition " if parent is None else ""
        lines.append(
            f"{pad}  CHANNELS {6 if parent is None else 3} {pos}Zrotation Yrotation Xrotation"
        )
        nxt = CMU_SKELETON[k + 1][1] if k + 1 < len(CMU_SKELETON) else None
        if name not in parent_of.values():
            lines += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 0 3", f"{pad}  }}"]
            # close this joint and every ancestor the next joint is not inside
            for level in range(d, depth[nxt] if nxt else -1, -1):
                lines.append(f"{'  ' * level}}}")
    lines += ["MOTION", f"Frames: {len(times)}", f"Frame Time: {times[1]:.9f}"]
    motion = np.concatenate(columns, axis=1)
    lines += [" ".join(f"{v:.6f}" for v in row) for row in motion]
    path.write_text("\n".join(lines) + "\n")
    return walk


def test_cmu_walk_imports_within_3_cm(tmp_path, capsys):
    bvh = tmp_path / "walk_cmu.bvh"
    walk = cmu_walk_bvh(bvh)
    out = tmp_path / "walk.txt"
    assert main(["motion", "import", str(bvh), "-o", str(out), "--no-pd-check"]) == 0
    report = json.loads((tmp_path / "walk.report.json").read_text())
    assert report["source"]["skeleton_map"] == "cmu"  # auto, by the joint names
    assert report["source"]["units"] == "cm" and report["source"]["up"] == "+z"
    clip = load_motion(out)
    assert clip.num_frames == walk.num_frames and clip.loop == "wrap"
    ours, _ = forward_kinematics(clip.skeleton, clip.poses)
    theirs, _ = forward_kinematics(walk.skeleton, walk.poses)
    error = np.linalg.norm(ours - theirs, axis=-1)
    print(
        f"CMU walk: mean per-joint error {error.mean() * 100:.2f} cm, max {error.max() * 100:.2f}"
    )
    assert error.mean() < 0.03
    assert report["position_error_m"]["mean"] < 0.05  # against the source's own proportions
    assert report["feet"]["penetration_cm"] == 0.0
    assert (
        report["feet"]["skate_cm_per_frame"]["mean"]
        <= (report["feet_before_cleanup"]["skate_cm_per_frame"]["mean"])
    )
    assert max(r["max"] for r in report["hinge_residual_deg"].values()) < 1.0


def test_a_yaml_map_folds_the_same_chains(tmp_path):
    bvh = tmp_path / "walk_cmu.bvh"
    cmu_walk_bvh(bvh, fps=30.0)
    names = {
        "root": "Hips",
        "chest": ["LowerBack", "Spine", "Spine1"],
        "neck": ["Neck", "Neck1", "Head"],
    }
    for S, s in (("Left", "left"), ("Right", "right")):
        names |= {
            f"{s}_hip": f"{S}UpLeg",
            f"{s}_knee": f"{S}Leg",
            f"{s}_ankle": f"{S}Foot",
            f"{s}_shoulder": f"{S}Arm",
            f"{s}_elbow": f"{S}ForeArm",
        }
    yaml_map = tmp_path / "suit.yaml"
    yaml_map.write_text("\n".join(f"{k}: {json.dumps(v)}" for k, v in names.items()) + "\n")
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    common = ["--no-pd-check", "--no-cleanup", "--units", "cm", "--up", "z"]
    assert main(["motion", "import", str(bvh), "-o", str(a), "--skeleton", "cmu", *common]) == 0
    assert (
        main(["motion", "import", str(bvh), "-o", str(b), "--skeleton", str(yaml_map), *common])
        == 0
    )
    assert np.allclose(load_motion(a).poses, load_motion(b).poses, atol=1e-12)


MIXAMO = [  # Y up, centimetres, facing +z, the character's left along +x, T-pose
    ("Hips", None, (0, 0, 0)),
    ("Spine", "Hips", (0, 10, 0)),
    ("Spine1", "Spine", (0, 12, 0)),
    ("Spine2", "Spine1", (0, 13, 0)),
    ("Neck", "Spine2", (0, 15, 0)),
    ("Head", "Neck", (0, 10, 0)),
    ("HeadTop_End", "Head", (0, 18, 0)),
    ("LeftShoulder", "Spine2", (6, 12, 0)),
    ("LeftArm", "LeftShoulder", (12, 0, 0)),
    ("LeftForeArm", "LeftArm", (28, 0, 0)),
    ("LeftHand", "LeftForeArm", (26, 0, 0)),
    ("LeftHandIndex1", "LeftHand", (9, 0, 1)),
    ("RightShoulder", "Spine2", (-6, 12, 0)),
    ("RightArm", "RightShoulder", (-12, 0, 0)),
    ("RightForeArm", "RightArm", (-28, 0, 0)),
    ("RightHand", "RightForeArm", (-26, 0, 0)),
    ("RightHandIndex1", "RightHand", (-9, 0, 1)),
    ("LeftUpLeg", "Hips", (9, -6, 0)),
    ("LeftLeg", "LeftUpLeg", (0, -44, 0)),
    ("LeftFoot", "LeftLeg", (0, -43, 0)),
    ("LeftToeBase", "LeftFoot", (0, -6, 12)),
    ("RightUpLeg", "Hips", (-9, -6, 0)),
    ("RightLeg", "RightUpLeg", (0, -44, 0)),
    ("RightFoot", "RightLeg", (0, -43, 0)),
    ("RightToeBase", "RightFoot", (0, -6, 12)),
]


def mixamo_bvh(path, frames, skeleton=MIXAMO):
    """`frames`: per frame {joint: (z, x, y) degrees} and a root position (cm)."""
    children = {p for _, p, _ in skeleton}
    lines, depth = ["HIERARCHY"], {}
    for k, (name, parent, offset) in enumerate(skeleton):
        d = 0 if parent is None else depth[parent] + 1
        depth[name] = d
        pad = "  " * d
        lines += [
            f"{pad}{'ROOT' if parent is None else 'JOINT'} mixamorig:{name}",
            f"{pad}{{",
            f"{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}",
        ]
        pos = "Xposition Yposition Zposition " if parent is None else ""
        lines.append(
            f"{pad}  CHANNELS {6 if parent is None else 3} {pos}Zrotation Xrotation Yrotation"
        )
        if name not in children:
            lines += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 1 0", f"{pad}  }}"]
            nxt = skeleton[k + 1][1] if k + 1 < len(skeleton) else None
            for level in range(d, depth[nxt] if nxt else -1, -1):
                lines.append(f"{'  ' * level}}}")
    lines += ["MOTION", f"Frames: {len(frames)}", "Frame Time: 0.0333333333"]
    for rotations, root in frames:
        row = list(root)
        for name, _, _ in skeleton:
            row += list(rotations.get(name, (0, 0, 0)))
        lines.append(" ".join(str(v) for v in row))
    path.write_text("\n".join(lines) + "\n")


def same_rotation(a, b):
    return quat.angle(quat.multiply(quat.conjugate(a), b)) < 1e-6


def test_mixamo_t_pose_clip_with_known_rotations(tmp_path):
    bvh = tmp_path / "mixamo.bvh"
    mixamo_bvh(
        bvh,
        [
            ({}, (0, 95, 0)),  # the T-pose itself
            ({"LeftForeArm": (0, 0, -90)}, (0, 95, 0)),  # left forearm swung forward (about y)
            (
                {"LeftUpLeg": (0, -30, 0), "LeftLeg": (0, 45, 0)},
                (10, 95, 20),
            ),  # hip flexed, knee bent
        ],
    )
    out = tmp_path / "mixamo.txt"
    args = ["motion", "import", str(bvh), "-o", str(out), "--no-pd-check", "--no-cleanup"]
    assert main(args) == 0
    report = json.loads((tmp_path / "mixamo.report.json").read_text())
    assert report["source"]["skeleton_map"] == "mixamo"
    clip = load_motion(out)
    sk, p = clip.skeleton, clip.poses
    assert clip.num_frames == 3

    def rot(f, name):
        o = sk.joint(name).pose_offset
        return p[f, o : o + 4]

    facing_z = about(Y, -90)  # humanoid3d faces +x; this source faces +z
    for f in range(3):
        assert same_rotation(p[f, 3:7], facing_z)
        assert same_rotation(rot(f, "right_shoulder"), about(X, -90))  # arm out to the right
        assert same_rotation(rot(f, "left_shoulder"), about(X, 90))
        for name in ("chest", "neck", "right_hip", "right_ankle", "left_ankle"):
            assert same_rotation(rot(f, name), about(X, 0)), (f, name)
    assert p[0, sk.joint("left_elbow").pose_offset] == pytest.approx(0.0, abs=1e-9)
    assert p[1, sk.joint("left_elbow").pose_offset] == pytest.approx(np.pi / 2, abs=1e-9)
    assert same_rotation(rot(2, "left_hip"), about(Z, 30))  # flexion: the leg forward
    assert p[2, sk.joint("left_knee").pose_offset] == pytest.approx(-np.pi / 4, abs=1e-9)
    # root: source centimetres times humanoid leg / source leg, +z of the source forward
    scale = (0.421546 + 0.40987) / 87.0
    assert np.allclose(p[2, :3] - p[0, :3], scale * np.array([10, 0, 20]), atol=1e-9)
    assert p[0, 1] == pytest.approx(95 * scale, abs=1e-9)
