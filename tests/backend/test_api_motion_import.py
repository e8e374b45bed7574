"""BVH uploads: retargeted onto the humanoid and stored as a clip (usable as upload:NAME) with
its quality report and source skeleton; a bad file is a 422 naming the line and field, and
nothing is stored."""

import numpy as np
import pytest
import yaml
from sqlalchemy import func, select

import mimic.envs  # noqa: F401  (registers the env the PD check runs)
from backend.models import MotionUpload
from mimic.envs.pd_tracking import open_loop_tracking
from mimic.motion import load_motion, motion_path
from mimic.motion.bvh_export import clip_to_bvh
from mimic.motion.skeleton_maps import HUMANOID_JOINTS

ROOT = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"


def uploads(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(MotionUpload.id)))


def walk_bvh() -> bytes:
    """The shipped walk on the humanoid's own skeleton (the export of `mimic motion export`)."""
    return clip_to_bvh(load_motion(motion_path("walk"))).encode()


def upload(svc, filename: str, data: bytes, **form):
    return svc.post("/api/motions", files={"file": (filename, data)}, data=form)


def test_bvh_upload_is_listed_with_its_report_and_source_skeleton(service, tmp_path):
    r = upload(service, "mywalk.bvh", walk_bvh(), skeleton="humanoid", fps="30")
    assert r.status_code == 201, r.text
    assert r.json()["source"] == "imported" and r.json()["loop"] == "wrap"
    listed = {m["name"]: m for m in service.get("/api/motions").json()}
    assert listed["mywalk"]["source"] == "imported"

    detail = service.get("/api/motions/mywalk").json()
    report = detail["import_report"]
    assert (
        report["source"]["file"] == "mywalk.bvh" and report["source"]["skeleton_map"] == "humanoid"
    )
    # a child process ran the open-loop PD check on the stored clip: the figures it gives here
    with service.db.session() as s:
        text = s.scalar(select(MotionUpload.text).where(MotionUpload.name == "mywalk"))
    clip = tmp_path / "humanoid3d_mywalk.txt"
    clip.write_text(text)
    assert report["pd_tracking"] == open_loop_tracking(clip)
    assert report["position_error_m"]["mean"] < 0.01
    assert set(report["position_error_m"]["per_joint"]) <= set(HUMANOID_JOINTS)
    assert {"right_knee", "left_elbow"} <= set(report["hinge_residual_deg"])
    assert report["feet"]["penetration_cm"] == 0.0 and "deg" in report["max_middle_hinge"]

    source = detail["source_skeleton"]
    assert len(source["frames"]) == len(detail["frames"])  # the viewer's instants
    # the export ends each arm at an End Site: no wrist joint to draw
    assert source["joint_names"] == [
        n for n in detail["joint_names"] if n not in ("right_wrist", "left_wrist")
    ]
    assert source["parents"][0] == -1 and all(
        0 <= p < i for i, p in enumerate(source["parents"]) if i
    )
    frames, clip = np.array(source["frames"]), np.array(detail["frames"])
    # the same skeleton: the source root goes where the clip's does (height aside: the
    # clip's feet were put on the ground)
    assert np.abs(frames[:, 0, [0, 2]] - clip[:, 0, [0, 2]]).max() < 0.01
    assert (
        "import_report" in detail
        and service.get("/api/motions/walk").json()["import_report"] is None
    )


def test_a_pd_check_that_cannot_finish_is_reported_and_the_clip_still_stored(sqlite_service):
    sqlite_service.settings.motion_check_timeout_s = 0.05  # not even MuJoCo's import
    r = upload(sqlite_service, "slow.bvh", walk_bvh(), skeleton="humanoid")
    assert r.status_code == 201, r.text
    report = sqlite_service.get("/api/motions/slow").json()["import_report"]
    assert report["pd_tracking"] == {"error": "the check did not finish within 0.05 s"}

    sqlite_service.settings.motion_check_timeout_s = 0  # off
    assert upload(sqlite_service, "unchecked.bvh", walk_bvh()).status_code == 201
    report = sqlite_service.get("/api/motions/unchecked").json()["import_report"]
    assert report["pd_tracking"] is None and uploads(sqlite_service) == 2


def test_an_imported_motion_is_a_job_config_reference(service):
    assert upload(service, "imported_walk.bvh", walk_bvh()).status_code == 201
    r = service.post("/api/jobs", {"kind": "render", "config": {"motion": "upload:imported_walk"}})
    assert r.status_code == 201, r.text
    clip = load_motion(r.json()["config"]["motion"])
    assert clip.num_frames == load_motion(motion_path("walk")).num_frames
    train = yaml.safe_load(
        (motion_path("walk").parents[1] / "configs" / "deepmimic_spinkick.yaml").read_text()
    )
    train["env"]["kwargs"]["motion"] = "upload:imported_walk"
    r = service.post("/api/jobs", {"kind": "train", "config": train})
    assert r.status_code == 201, r.text


def test_a_yaml_joint_map_upload_drives_the_import(sqlite_service):
    svc = sqlite_service
    joint_map = yaml.safe_dump({j: j for j in HUMANOID_JOINTS if not j.endswith("wrist")})
    files = {"file": ("mapped.bvh", walk_bvh()), "joint_map": ("mine.yaml", joint_map.encode())}
    r = svc.post("/api/motions", files=files)
    assert r.status_code == 201, r.text
    assert (
        svc.get("/api/motions/mapped").json()["import_report"]["source"]["skeleton_map"] == "mine"
    )
    bad = {"file": ("badmap.bvh", walk_bvh()), "joint_map": ("bad.yaml", b"tail: Spine\n")}
    r = svc.post("/api/motions", files=bad)
    assert r.status_code == 422 and r.json()["detail"].startswith("bad.yaml: 'tail' is not")
    assert uploads(svc) == 1


def test_import_options_are_checked(sqlite_service):
    svc = sqlite_service
    for form in ({"skeleton": "/etc/passwd"}, {"fps": "0"}, {"fps": "nan"}, {"up": "w"}):
        r = upload(svc, "opt.bvh", walk_bvh(), **form)
        assert r.status_code == 422, (form, r.text)
        (err,) = r.json()["detail"]
        assert err["loc"] == ["body", next(iter(form))]
    clip = motion_path("jump").read_bytes()
    r = upload(svc, "jump.txt", clip, skeleton="cmu")
    assert r.status_code == 422 and "apply to .bvh files only" in r.json()["detail"]
    assert uploads(svc) == 0


def bvh_text(
    channels="Zrotation Xrotation Yrotation",
    count=None,
    frames=None,
    rows=None,
    frame_time="0.0333333",
    joints=None,
) -> str:
    """A three-joint chain; 2 frames of 9 values unless told otherwise."""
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
    rows = ["0 90 0 0 0 0 1 2 3", "0 90 0 0 0 0 4 5 6"] if rows is None else rows
    lines = [
        "HIERARCHY",
        "ROOT Hips",
        "{",
        "  OFFSET 0 0 0",
        f"  {ROOT}",
        *body,
        "}",
        "MOTION",
        f"Frames: {len(rows) if frames is None else frames}",
        f"Frame Time: {frame_time}",
        *rows,
    ]
    return "\n".join(lines) + "\n"


def deep(n: int) -> str:
    chain = [f"JOINT J{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation" for i in range(n)]
    return bvh_text(joints=chain + ["}"] * n)


def unplaceable() -> str:
    """The walk with its left knee renamed: the humanoid map finds no left_knee."""
    return walk_bvh().decode().replace("JOINT left_knee", "JOINT left_calf")


BAD = {
    "truncated frames": (bvh_text(frames=5), "line 21: the file ends where frame 2 of 5"),
    "truncated hierarchy": ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n", "line 5: the file ends"),
    "channel count": (bvh_text(count=4), "line 9: Spine CHANNELS: says 4 channels but lists 3"),
    "values per frame": (
        bvh_text(rows=["0 90 0 0 0 0 1 2 3", "0 90 0 0 0 0 4 5"]),
        "line 20: frame 1: expected 9 values (one per channel), got 8",
    ),
    "unknown channel": (
        bvh_text(channels="Zrotation Wrotation Yrotation"),
        "line 9: Spine CHANNELS: unknown channel name 'Wrotation'",
    ),
    "NaN": (
        bvh_text(rows=["0 90 0 0 0 0 1 2 3", "0 90 0 0 0 0 4 nan 6"]),
        "line 20: frame 1, Spine.Xrotation: expected a finite number, got 'nan'",
    ),
    "zero frame time": (bvh_text(frame_time="0"), "line 18: Frame Time: must be between"),
    "absurd frame time": (bvh_text(frame_time="1e9"), "line 18: Frame Time: must be between"),
    "absurd frame count": (bvh_text(frames=10**12), "line 17: Frames: must be between 2 and"),
    "too many joints": (deep(5000), "line 4098: more than 1024 joints"),
    "joint the map cannot place": (unplaceable(), "left_knee needs source joint 'left_knee'"),
}


@pytest.mark.parametrize("case", BAD)
def test_a_bad_bvh_is_422_naming_line_and_field_and_stores_nothing(sqlite_service, case):
    text, expected = BAD[case]
    r = upload(sqlite_service, "take.bvh", text.encode(), skeleton="humanoid")
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("take.bvh: ") and expected in r.json()["detail"]
    assert "/tmp" not in r.json()["detail"]  # the upload's name, not the server's file
    assert uploads(sqlite_service) == 0


def test_a_bad_bvh_stores_nothing_on_postgresql_too(service):
    r = upload(service, "take.bvh", bvh_text(frames=5).encode())
    assert r.status_code == 422 and "take.bvh: line 21" in r.json()["detail"]
    assert uploads(service) == 0


def test_a_bvh_past_the_upload_limit_is_413_and_stores_nothing(sqlite_service):
    svc = sqlite_service
    limit = svc.settings.max_upload_bytes
    just_over = walk_bvh() + b" " * (limit + 1 - len(walk_bvh()))  # refused by the handler
    r = upload(svc, "big.bvh", just_over)
    assert r.status_code == 413 and str(limit) in r.json()["detail"]
    huge = deep(100_000).encode()  # a 100k-joint hierarchy: megabytes, refused as it streams
    assert len(huge) > limit
    assert upload(svc, "huge.bvh", huge).status_code == 413
    assert uploads(svc) == 0
