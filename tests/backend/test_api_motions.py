"""Motions: shipped and uploaded; uploads validated by the engine's loader and size-limited;
detail carries joint positions at 30 Hz from numpy forward kinematics."""

import json

import numpy as np
from sqlalchemy import func, select

from backend.models import MotionUpload
from mimic.motion import load_motion, motion_path


def uploads(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(MotionUpload.id)))


def test_shipped_motion_detail_at_30_hz(sqlite_service):
    svc = sqlite_service
    listed = {m["name"]: m for m in svc.get("/api/motions").json()}
    assert listed["walk"]["source"] == "shipped"
    detail = svc.get("/api/motions/walk").json()
    motion = load_motion(motion_path("walk"))
    assert len(detail["frames"]) == int(np.floor(motion.duration * 30 + 1e-9)) + 1
    assert len(detail["frames"][0]) == len(detail["joint_names"]) == len(detail["parents"])
    # joint 0 is the root: its position is the pose's root position at t = 10/30 s
    root = motion.sample_pose(np.array([10 / 30]))[0, :3]
    assert np.allclose(detail["frames"][10][0], root, atol=1e-4)
    assert svc.get("/api/motions/nosuch").status_code == 404


def test_upload_valid_clip_then_view_it(service):
    text = motion_path("jump").read_bytes()
    r = service.post("/api/motions", files={"file": ("myjump.txt", text)})
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "myjump" and r.json()["source"] == "uploaded"
    assert service.get("/api/motions/myjump").json()["num_frames"] == r.json()["num_frames"]
    dup = service.post("/api/motions", files={"file": ("myjump.txt", text)})
    assert dup.status_code == 409
    shipped_name = service.post("/api/motions", files={"file": ("walk.txt", text)})
    assert shipped_name.status_code == 409
    assert uploads(service) == 1


def test_bad_upload_is_422_with_the_reason_and_stores_nothing(service):
    clip = json.loads(motion_path("walk").read_text())
    clip["Frames"][3] = clip["Frames"][3][:10]
    r = service.post("/api/motions", files={"file": ("broken.txt", json.dumps(clip).encode())})
    assert r.status_code == 422
    assert "broken.txt" in r.json()["detail"] and "frame 3" in r.json()["detail"]
    r = service.post("/api/motions", files={"file": ("bin.txt", b"\xff\xfe\x00")})
    assert r.status_code == 422 and "UTF-8" in r.json()["detail"]
    assert uploads(service) == 0


def test_oversize_upload_is_413_and_stores_nothing(service):
    limit = service.settings.max_upload_bytes
    just_over = b" " * (limit + 1)  # within the request limit: refused by the handler
    r = service.post("/api/motions", files={"file": ("big.txt", just_over)})
    assert r.status_code == 413 and str(limit) in r.json()["detail"]
    far_over = b" " * (limit * 2)  # refused while the body streams in
    r = service.post("/api/motions", files={"file": ("big.txt", far_over)})
    assert r.status_code == 413
    assert uploads(service) == 0
