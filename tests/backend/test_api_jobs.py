"""Jobs over REST: submit validates with the engine's schema and queues a message; list,
filters, pagination; cancel, retry, clone; bad input changes nothing."""

from sqlalchemy import func, select

from backend.models import Job, JobEvent
from mimic.motion import motion_path

RENDER = {"kind": "render", "config": {"motion": "walk", "seconds": 1, "width": 64, "height": 64}}


def count_jobs(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(Job.id)))


def test_submit_resolves_the_config_and_queues_one_message(service):
    r = service.post("/api/jobs", RENDER)
    assert r.status_code == 201, r.text
    job = r.json()
    assert job["state"] == "queued" and job["attempts"] == 0
    assert job["config"]["fps"] == 30.0  # defaults of the engine's model filled in
    assert service.queue.depth() == 1
    detail = service.get(f"/api/jobs/{job['id']}").json()
    assert [e["type"] for e in detail["events"]] == ["submitted"]


def test_bad_config_is_422_naming_the_field_and_stores_nothing(service):
    r = service.post("/api/jobs", {"kind": "render", "config": {"motion": "walk", "width": 33}})
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "config", "width"] and "multiple of 2" in err["msg"]
    r = service.post("/api/jobs", {"kind": "render", "config": {"motion": "nosuchclip"}})
    assert r.status_code == 422 and "nosuchclip" in r.json()["detail"][0]["msg"]
    r = service.post("/api/jobs", {"kind": "nosuchkind", "config": {}})
    assert r.status_code == 422 and "known kinds" in r.json()["detail"][0]["msg"]
    r = service.post("/api/jobs", {"kind": "synthetic", "config": {"stepz": 3}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "config", "stepz"]
    assert count_jobs(service) == 0
    assert service.queue.depth() == 0


def test_list_filters_and_pages(service):
    ids = [service.post("/api/jobs", RENDER).json()["id"] for _ in range(3)]
    ids.append(service.post("/api/jobs", {"kind": "synthetic", "config": {}}).json()["id"])
    page = service.get("/api/jobs", params={"limit": 2}).json()
    assert page["total"] == 4 and [j["id"] for j in page["items"]] == ids[::-1][:2]
    page2 = service.get("/api/jobs", params={"limit": 2, "offset": 2}).json()
    assert [j["id"] for j in page2["items"]] == ids[::-1][2:]
    assert service.get("/api/jobs", params={"kind": "synthetic"}).json()["total"] == 1
    assert service.get("/api/jobs", params={"state": "running"}).json()["total"] == 0
    assert service.get("/api/jobs", params={"state": "bogus"}).status_code == 422


def test_cancel_queued_then_retry(service):
    job_id = service.post("/api/jobs", RENDER).json()["id"]
    r = service.post(f"/api/jobs/{job_id}/cancel")
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    assert service.post(f"/api/jobs/{job_id}/cancel").status_code == 409
    r = service.post(f"/api/jobs/{job_id}/retry")
    assert r.status_code == 200 and r.json()["state"] == "queued"
    assert service.post(f"/api/jobs/{job_id}/retry").status_code == 409
    with service.db.session() as s:
        types = s.scalars(select(JobEvent.type).where(JobEvent.job_id == job_id)).all()
    assert types == ["submitted", "cancelled", "retried"]
    assert service.get("/api/jobs/999").status_code == 404


def test_clone_merges_overrides_and_validates(service):
    src = service.post("/api/jobs", {**RENDER, "name": "walk render"}).json()
    r = service.post(f"/api/jobs/{src['id']}/clone", {"overrides": {"seconds": 2.5}})
    assert r.status_code == 201
    clone = r.json()
    assert clone["source_job_id"] == src["id"] and clone["name"] == "walk render"
    assert clone["config"] == {**src["config"], "seconds": 2.5}
    bad = service.post(f"/api/jobs/{src['id']}/clone", {"overrides": {"seconds": -1}})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == [
        "body",
        "config",
        "seconds",
    ]
    assert count_jobs(service) == 2


def test_experiments_group_jobs(service):
    r = service.post("/api/experiments", {"name": "walkers", "tags": ["ppo"], "notes": "first"})
    assert r.status_code == 201
    exp = r.json()
    assert service.post("/api/experiments", {"name": "walkers"}).status_code == 409
    job = service.post("/api/jobs", {**RENDER, "experiment_id": exp["id"]}).json()
    assert job["experiment_id"] == exp["id"]
    service.post("/api/jobs", RENDER)
    assert service.get("/api/jobs", params={"experiment_id": exp["id"]}).json()["total"] == 1
    assert service.get(f"/api/experiments/{exp['id']}").json()["jobs"] == {"queued": 1}
    r = service.client.patch(
        f"/api/experiments/{exp['id']}", json={"tags": ["ppo", "walk"]}, headers=service.auth
    )
    assert r.json()["tags"] == ["ppo", "walk"] and r.json()["notes"] == "first"
    bad = service.post("/api/jobs", {**RENDER, "experiment_id": 12345})
    assert bad.status_code == 422 and count_jobs(service) == 2


def test_oversize_request_body_is_413_and_stores_nothing(service):
    big = {"kind": "synthetic", "config": {}, "name": "x" * 100, "pad": "y" * (2 << 20)}
    r = service.post("/api/jobs", big)
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    assert count_jobs(service) == 0


def test_kinds_publish_their_json_schema(service):
    kinds = {k["name"]: k for k in service.get("/api/kinds").json()}
    assert {"render", "synthetic"} <= set(kinds)
    props = kinds["render"]["config_schema"]["properties"]
    assert (
        props["width"]["multipleOf"] == 2
        and "motion" in kinds["render"]["config_schema"]["required"]
    )


def test_configs_may_reference_uploaded_motions_and_checkpoints(service):
    from mimic.motion import motion_path

    text = motion_path("jump").read_bytes()
    assert service.post("/api/motions", files={"file": ("myjump.txt", text)}).status_code == 201
    r = service.post("/api/jobs", {"kind": "render", "config": {"motion": "upload:myjump"}})
    assert r.status_code == 201, r.text
    path = r.json()["config"]["motion"]
    assert path.endswith(".txt") and "/artifacts/motions/" in path
    assert open(path, "rb").read() == text
    for config, msg in [
        ({"motion": "upload:nosuch"}, "no uploaded motion named 'nosuch'"),
        ({"motion": "job:1"}, "job 1 has no checkpoint"),
        ({"motion": "checkpoint:abc"}, "no checkpoint 'abc'"),
    ]:
        bad = service.post("/api/jobs", {"kind": "render", "config": config})
        assert bad.status_code == 422
        (err,) = bad.json()["detail"]
        assert err["loc"] == ["body", "config", "motion"] and err["msg"] == msg
    assert count_jobs(service) == 1


def test_server_file_paths_are_refused_unless_embedded(service):
    """On a shared server (PostgreSQL) a config may not name the server's files; embedded
    (the researcher's own machine) it may."""
    clip = str(motion_path("walk").resolve())
    submitted = []
    for value in (clip, "../motions/humanoid3d_walk.txt", "~/clip.txt"):
        r = service.post("/api/jobs", {"kind": "render", "config": {"motion": value}})
        submitted.append(r.status_code)
        if r.status_code == 422:
            (err,) = r.json()["detail"]
            assert err["loc"] == ["body", "config", "motion"]
    if service.settings.server_paths_allowed:
        assert submitted[0] == 201 and count_jobs(service) == 1
    else:
        assert submitted == [422, 422, 422]
        r = service.post("/api/jobs", {"kind": "render", "config": {"motion": clip}})
        assert "server file path" in r.json()["detail"][0]["msg"]
        assert count_jobs(service) == 0 and service.queue.depth() == 0
    # a shipped clip's name is not a path
    assert service.post("/api/jobs", RENDER).status_code == 201
