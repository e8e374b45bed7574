"""Hostile input: every one is a 4xx naming the problem and stores nothing."""

import json
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from sqlalchemy import event, func, select

from backend.models import Experiment, Job, MotionUpload
from backend.routes.health import READY_TTL_S
from mimic.motion import motion_path


def counts(svc) -> tuple[int, int, int]:
    with svc.db.session() as s:
        return tuple(
            s.scalar(select(func.count()).select_from(model))
            for model in (Job, MotionUpload, Experiment)
        )


def post_raw(svc, path: str, body: str):
    headers = {"content-type": "application/json"}
    return svc.post(path, content=body.encode(), headers=headers)


@pytest.mark.parametrize(
    "body, problem",
    [
        ('{"kind": "synthetic", "config": {"steps": NaN}}', "NaN is not valid JSON"),
        ('{"kind": "synthetic", "config": {"lr": Infinity}}', "Infinity is not valid JSON"),
        ('{"kind": "synthetic", "config": {"lr": -Infinity}}', "-Infinity is not valid JSON"),
        ('{"kind": "synthetic", "config": ' + "[" * 100_000 + "]" * 100_000 + "}", "too deep"),
        ('{"kind": "synthetic", "config": {"x": ' + "[" * 65 + "]" * 65 + "}}", "too deep"),
    ],
)
def test_non_standard_or_deep_json_body_is_422(service, body, problem):
    r = post_raw(service, "/api/jobs", body)
    assert r.status_code == 422, r.text
    assert problem.replace("too deep", "nested too deeply") in r.json()["detail"][0]["msg"]
    assert counts(service) == (0, 0, 0)
    r = post_raw(service, "/api/experiments", '{"name": "e", "notes": "", "tags": [NaN]}')
    assert r.status_code == 422 and counts(service) == (0, 0, 0)


def test_a_5000_character_motion_name_is_422(service):
    long = "a" * 5000
    r = service.post("/api/jobs", {"kind": "render", "config": {"motion": long}})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "config", "motion"]
    assert service.get(f"/api/motions/{long}").status_code == 422
    files = {"file": ("x.txt", motion_path("walk").read_bytes())}
    r = service.post("/api/motions", files=files, data={"name": long})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "name"]
    r = service.post("/api/motions", files={"file": ("b" * 150 + ".txt", b"{}")})
    assert r.status_code == 422 and "must match" in r.json()["detail"]
    assert counts(service) == (0, 0, 0)


@pytest.mark.parametrize("name", [".", "..", ".hidden"])
def test_dot_motion_names_are_422(service, name):
    files = {"file": ("x.txt", motion_path("walk").read_bytes())}
    r = service.post("/api/motions", files=files, data={"name": name})
    assert r.status_code == 422, r.text
    r = service.post("/api/motions", files={"file": (f"{name}.txt", files["file"][1])})
    assert r.status_code == 422, r.text
    assert counts(service) == (0, 0, 0)


def test_last_event_id_beyond_int64_is_422(service):
    job_id = service.post("/api/jobs", {"kind": "synthetic", "config": {}}).json()["id"]
    url = f"/api/jobs/{job_id}/metrics/stream"
    for value, problem in (
        ("9" * 20, "at most 9223372036854775807"),
        (str(2**63), "at most 9223372036854775807"),
        ("²".encode(), "metric row id"),
        ("-1", "metric row id"),
    ):
        r = service.get(url, headers={"Last-Event-ID": value})
        assert r.status_code == 422 and problem in r.json()["detail"], (value, r.text)


def clip_with_duration(duration: float) -> bytes:
    clip = json.loads(motion_path("walk").read_text())
    clip["Frames"] = clip["Frames"][:2]
    clip["Frames"][0][0] = duration
    return json.dumps(clip).encode()


@pytest.mark.parametrize("duration", [3600.0, 1e15, 1e308])
def test_huge_frame_durations_are_422(service, duration):
    files = {"file": ("slow.txt", clip_with_duration(duration))}
    r = service.post("/api/motions", files=files)
    assert r.status_code == 422, r.text
    assert "slow.txt: frame 0: duration must be at most 10.0 s" in r.json()["detail"]
    assert counts(service) == (0, 0, 0)


def test_deeply_nested_upload_is_422(service):
    files = {"file": ("deep.txt", b"[" * 100_000 + b"]" * 100_000)}
    r = service.post("/api/motions", files=files)
    assert r.status_code == 422 and "deep.txt: JSON nested too deeply" in r.json()["detail"]
    assert counts(service) == (0, 0, 0)


def test_longest_clip_view_is_bounded(sqlite_service):
    """A clip of the longest allowed duration is viewed at a lower rate, not 18,000 frames."""
    clip = json.loads(motion_path("walk").read_text())
    clip["Frames"] = [clip["Frames"][0]] * 61
    for row in clip["Frames"]:
        row[0] = 10.0  # 600 s
    files = {"file": ("long.txt", json.dumps(clip).encode())}
    assert sqlite_service.post("/api/motions", files=files).status_code == 201
    detail = sqlite_service.get("/api/motions/long").json()
    assert detail["duration"] == 600.0
    assert len(detail["frames"]) == 3600 and detail["fps"] == pytest.approx(3599 / 600)


def test_dashboard_and_api_carry_security_headers(sqlite_service):
    for path in ("/", "/api/health", "/api/jobs"):
        r = sqlite_service.get(path)
        assert r.headers["x-content-type-options"] == "nosniff", path
        assert r.headers["x-frame-options"] == "DENY"
        assert r.headers["referrer-policy"] == "no-referrer"
        csp = r.headers["content-security-policy"]
        assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp


def test_no_page_loads_a_third_party_script_and_every_page_has_a_policy(sqlite_service):
    client = sqlite_service.client
    assert sqlite_service.get("/api/docs").status_code == 404  # Swagger UI came from a CDN
    spec = client.get("/api/openapi.json")
    assert spec.status_code == 200 and "/api/jobs" in spec.json()["paths"]
    for path in ("/", "/api/openapi.json", "/api/health"):
        policy = client.get(path).headers["content-security-policy"]
        assert "default-src 'self'" in policy and "frame-ancestors 'none'" in policy


def test_a_crowd_of_readiness_probes_costs_one_check_a_second(sqlite_service):
    checks = []

    def count(conn, cursor, statement, *_) -> None:
        if statement == "SELECT 1":
            checks.append(1)

    event.listen(sqlite_service.db.engine, "before_cursor_execute", count)
    started = time.monotonic()
    try:
        with ThreadPoolExecutor(32) as pool:
            answers = list(pool.map(lambda _: sqlite_service.client.get("/api/ready"), range(64)))
    finally:
        event.remove(sqlite_service.db.engine, "before_cursor_execute", count)
    took = time.monotonic() - started
    assert [r.status_code for r in answers] == [200] * 64
    assert all(r.json()["home"] == "ok" for r in answers)
    assert 1 <= len(checks) <= 1 + took / READY_TTL_S  # not one per request
