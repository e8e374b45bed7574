"""Export -> import with the humanoid's own skeleton gives the clip back."""

import json

import numpy as np
import pytest

from mimic import quat
from mimic.cli import main
from mimic.motion import load_motion, motion_path
from mimic.motion.bvh import read_bvh
from mimic.motion.bvh_export import quat_to_zxy


def rotation_errors(a, b):
    """Largest rotation difference (rad) over joints, and root position difference (m)."""
    worst = 0.0
    for j in a.skeleton.joints:
        o = j.pose_offset
        if j.type in ("none", "spherical"):
            s = slice(o + 3, o + 7) if j.type == "none" else slice(o, o + 4)
            d = quat.angle(quat.multiply(quat.conjugate(a.poses[:, s]), b.poses[:, s]))
        elif j.type == "revolute":
            d = np.abs(a.poses[:, o] - b.poses[:, o])
        else:
            continue
        worst = max(worst, float(d.max()))
    return worst, float(np.abs(a.poses[:, :3] - b.poses[:, :3]).max())


@pytest.mark.parametrize("name, fps", [("walk", 30), ("spinkick", 60)])
def test_export_import_round_trip(tmp_path, name, fps):
    bvh, clip = tmp_path / f"{name}.bvh", tmp_path / f"{name}.txt"
    assert main(["motion", "export", name, "--format", "bvh", "-o", str(bvh)]) == 0
    source = read_bvh(bvh)
    assert source.joints[0].channels[3:] == ("Zrotation", "Xrotation", "Yrotation")
    args = ["motion", "import", str(bvh), "--skeleton", "humanoid", "--fps", str(fps)]
    assert main([*args, "-o", str(clip), "--no-cleanup", "--no-pd-check"]) == 0
    original, back = load_motion(motion_path(name)), load_motion(clip)
    assert back.num_frames == original.num_frames and back.loop == original.loop
    assert np.allclose(back.frame_times, original.frame_times, atol=1e-9)
    rot, root = rotation_errors(original, back)
    print(f"{name}: max rotation error {rot:.2e} rad, root {root:.2e} m")
    assert rot < 1e-6 and root < 1e-6
    report = json.loads((tmp_path / f"{name}.report.json").read_text())
    assert report["position_error_m"]["max"] < 1e-6


def test_import_runs_the_pd_check(tmp_path):
    bvh, clip = tmp_path / "walk.bvh", tmp_path / "walk.txt"
    assert main(["motion", "export", "walk", "-o", str(bvh)]) == 0
    assert main(["motion", "import", str(bvh), "-o", str(clip)]) == 0
    pd = json.loads((tmp_path / "walk.report.json").read_text())["pd_tracking"]
    assert pd["episodes"] == 2 and 0.0 < pd["time_to_fall_s"] <= pd["horizon_s"]


def test_zxy_angles_rebuild_the_rotation():
    rng = np.random.default_rng(0)
    q = quat.normalize(rng.normal(size=(100, 4)))
    z, x, y = np.moveaxis(quat_to_zxy(q), -1, 0)
    axes = np.eye(3)
    back = quat.multiply(
        quat.multiply(quat.about_axis(axes[2], z), quat.about_axis(axes[0], x)),
        quat.about_axis(axes[1], y),
    )
    assert np.allclose(quat.angle(quat.multiply(quat.conjugate(q), back)), 0.0, atol=1e-7)
