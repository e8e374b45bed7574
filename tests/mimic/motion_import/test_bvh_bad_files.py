"""Bad BVH files through `mimic motion import`: one clear error naming the line and field,
nothing written, memory bounded."""

import tracemalloc

import pytest

from mimic.cli import main
from mimic.motion.bvh import BvhFormatError, read_bvh


def bvh_text(
    channels="Zrotation Xrotation Yrotation",
    count=None,
    frames=None,
    rows=None,
    frame_time="0.0333333",
    joints=None,
):
    """A three-joint chain; 2 frames of 12 values unless told otherwise."""
    count = len(channels.split()) if count is None else count
    body = joints or [
        "JOINT Spine",
        "{",
        "  OFFSET 0 10 0",
        f"  CHANNELS {count} {channels}",
        "  End Site",
        "  {",
        "    OFFSET 0 10 0",
        "  }",
        "}",
    ]
    rows = rows if rows is not None else ["0 90 0 0 0 0 1 2 3", "0 90 0 0 0 0 4 5 6"]
    lines = [
        "HIERARCHY",
        "ROOT Hips",
        "{",
        "  OFFSET 0 0 0",
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        *body,
        "}",
        "MOTION",
        f"Frames: {len(rows) if frames is None else frames}",
        f"Frame Time: {frame_time}",
        *rows,
    ]
    return "\n".join(lines) + "\n"


CASES = {
    "truncated frames": (bvh_text(frames=5), "line 21: the file ends where frame 2 of 5"),
    "truncated hierarchy": (
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n",
        "line 5: the file ends where the CHANNELS of Hips should be",
    ),
    "channel count": (bvh_text(count=4), "line 9: Spine CHANNELS: says 4 channels but lists 3"),
    "values per frame": (
        bvh_text(rows=["0 90 0 0 0 0 1 2 3", "0 90 0 0 0 0 4 5"]),
        "line 20: frame 1: expected 9 values (one per channel), got 8",
    ),
    "unknown channel": (
        bvh_text(channels="Zrotation Wrotation Yrotation"),
        "line 9: Spine CHANNELS: unknown channel name 'Wrotation'",
    ),
    "NaN value": (
        bvh_text(rows=["0 90 0 0 0 0 1 2 3", "0 90 0 0 0 0 4 nan 6"]),
        "line 20: frame 1, Spine.Xrotation: expected a finite number, got 'nan'",
    ),
    "NaN offset": (
        bvh_text().replace("OFFSET 0 10 0", "OFFSET 0 nan 0", 1),
        "line 8: Spine OFFSET",
    ),
    "text value": (
        bvh_text(rows=["0 90 0 0 0 0 1 2 3", "0 ninety 0 0 0 0 4 5 6"]),
        "line 20: frame 1, Hips.Yposition: expected a finite number, got 'ninety'",
    ),
    "zero frame time": (bvh_text(frame_time="0"), "line 18: Frame Time: must be between"),
    "absurd frame time": (bvh_text(frame_time="1e9"), "line 18: Frame Time: must be between"),
    "NaN frame time": (bvh_text(frame_time="nan"), "line 18: Frame Time: must be between"),
    "too many frames": (bvh_text(frames=10**12), "line 17: Frames: must be between 2 and 100000"),
    "too long": (bvh_text(frames=90_000, frame_time="0.01"), "line 18: Frames x Frame Time"),
    "trailing data": (bvh_text() + "1 2 3\n", "line 21: data after the 2 frames"),
    "not a BVH": ("hello\n", "line 1: a BVH file starts with 'HIERARCHY'"),
}


def run_import(tmp_path, text, capsys, *extra):
    src, out = tmp_path / "in.bvh", tmp_path / "out.txt"
    src.write_text(text)
    rc = main(["motion", "import", str(src), "-o", str(out), "--no-pd-check", *extra])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert not out.exists() and not (tmp_path / "out.report.json").exists()  # nothing written
    assert err.count("\n") == 1 and err.startswith("mimic: error: ")
    return err


@pytest.mark.parametrize("case", CASES)
def test_bad_file_names_line_and_field(tmp_path, capsys, case):
    text, expected = CASES[case]
    err = run_import(tmp_path, text, capsys, "--skeleton", "humanoid")
    assert f"{tmp_path / 'in.bvh'}: {expected}" in err


def test_100k_joint_hierarchy_stops_at_the_cap(tmp_path, capsys):
    deep = []
    for i in range(100_000):
        deep += [f"JOINT J{i}", "{", "OFFSET 0 1 0", "CHANNELS 1 Zrotation"]
    text = bvh_text(joints=deep + ["}"] * 100_000)
    err = run_import(tmp_path, text, capsys)
    assert "line 4098: more than 1024 joints" in err


def test_joint_the_map_cannot_place(tmp_path, capsys):
    from test_bvh_retarget import MIXAMO, mixamo_bvh

    path = tmp_path / "mixamo.bvh"
    mixamo_bvh(path, [({}, (0, 95, 0)), ({}, (0, 95, 0))])
    renamed = path.read_text().replace("JOINT mixamorig:LeftLeg", "JOINT mixamorig:LeftCalf")
    err = run_import(tmp_path, renamed, capsys, "--skeleton", "mixamo")
    assert "left_knee needs source joint 'LeftLeg', which the file lacks" in err
    # the left shin hung from the hips beside the thigh: the left knee has no place
    moved = [(n, "Hips" if n == "LeftLeg" else p, o) for n, p, o in MIXAMO]
    mixamo_bvh(path, [({}, (0, 95, 0)), ({}, (0, 95, 0))], moved)
    err = run_import(tmp_path, path.read_text(), capsys, "--skeleton", "mixamo")
    assert (
        "(JOINT mixamorig:LeftLeg): mapped to left_knee, but not below left_hip's "
        "mixamorig:LeftUpLeg: the map cannot place it"
    ) in err


def test_yaml_map_naming_no_humanoid_joint(tmp_path, capsys):
    bad = tmp_path / "map.yaml"
    bad.write_text("root: Hips\ntail: Spine\n")
    err = run_import(tmp_path, bvh_text(), capsys, "--skeleton", str(bad))
    assert "'tail' is not a humanoid joint" in err


def test_huge_line_and_huge_count_stay_in_bounded_memory(tmp_path):
    huge = tmp_path / "huge.bvh"
    head = bvh_text(rows=[], frames=50_000, frame_time="0.01").encode()
    with huge.open("wb") as f:  # one 64 MB line where frame 0 should be
        f.write(head)
        f.write(b"1 " * (32 * 1024 * 1024))
    tracemalloc.start()
    with pytest.raises(BvhFormatError, match=r"line 19: longer than \d+ characters"):
        read_bvh(huge)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 64 * 1024 * 1024  # the 50k x 9 array (3.6 MB) and one bounded line


@pytest.mark.parametrize("fps", ["0", "nan", "1e6"])
def test_absurd_target_rate(tmp_path, capsys, fps):
    err = run_import(tmp_path, bvh_text(), capsys, "--fps", fps)
    assert "--fps must be between 1 and 1000" in err
