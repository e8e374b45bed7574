"""The adversarial probe's medium cases that one request shows: each is a 4xx that
names the field and stores nothing, lists leave configs out, and a checkpoint download is
streamed."""

import hashlib
import json
import os
import stat
import tracemalloc

import pytest
from sqlalchemy import func, select

from backend import lifecycle
from backend.db import Database
from backend.models import Checkpoint, Job, MotionUpload
from backend.queue import JobQueue
from backend.settings import Settings
from mimic.motion import motion_path


def jobs(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(Job.id)))


def post_raw(svc, body: str):
    return svc.post(
        "/api/jobs", content=body.encode(), headers={"content-type": "application/json"}
    )


@pytest.mark.parametrize(
    "body",
    [
        '{"kind": "synthetic", "config": {"steps": 1e999}}',  # a bounded field (was a 500)
        '{"kind": "train", "config": {"algo": {"name": "ppo", "actor_lr": 1e999}}}',
        '{"kind": "synthetic", "config": {"lr": -1E400}}',
    ],
)
def test_a_number_that_parses_to_infinity_is_422_naming_it(service, body):
    r = post_raw(service, body)
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    number = "1E400" if "1E400" in body else "1e999"
    assert err["loc"] == ["body"] and number in err["msg"] and "finite" in err["msg"]
    assert jobs(service) == 0


@pytest.mark.parametrize(
    "kind,config,field",
    [
        ("train", {"algo": {"name": "ppo", "actor_lr": 6.9}}, "actor_lr"),
        ("train", {"algo": {"name": "ppo", "critic_lr": 2.0}}, "critic_lr"),
        ("train", {"algo": {"name": "amp", "disc": {"lr": 1.5}}}, "lr"),
        ("milo", {"bc_lr": 10.0}, "bc_lr"),
    ],
)
def test_a_learning_rate_above_one_is_422_naming_it(service, kind, config, field):
    r = service.post("/api/jobs", {"kind": kind, "config": config})
    assert r.status_code == 422, r.text
    errs = [e for e in r.json()["detail"] if e["loc"][-1] == field]
    assert errs and "less than or equal to 1" in errs[0]["msg"], r.json()["detail"]
    assert jobs(service) == 0


def test_a_config_over_the_limit_is_413_naming_it(service):
    big = {"steps": 3, "padding": "x" * (service.settings.max_config_bytes + 1)}
    r = service.post("/api/jobs", {"kind": "synthetic", "config": big})
    assert r.status_code == 413, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "config"]
    assert f"the limit is {service.settings.max_config_bytes}" in err["msg"]
    assert jobs(service) == 0
    src = service.post("/api/jobs", {"kind": "synthetic", "config": {"steps": 3}}).json()
    r = service.post(f"/api/jobs/{src['id']}/clone", {"overrides": big})
    assert r.status_code == 413 and r.json()["detail"][0]["loc"] == ["body", "overrides"]
    assert jobs(service) == 1


def test_lists_never_carry_configs(service):
    """Jobs stored with a config of 1 MB each (before the limit existed): the list and the
    dashboard's table stay small, the detail has the config."""
    render = {"motion": "walk", "padding": "x" * (1 << 20)}
    with service.db.session() as s:
        ids = [lifecycle.create_job(s, "render", render, max_attempts=1).id for _ in range(5)]
    page = service.get("/api/jobs")
    assert page.status_code == 200 and len(page.content) < 20_000, len(page.content)
    assert [j["id"] for j in page.json()["items"]] == ids[::-1]
    assert all("config" not in j for j in page.json()["items"])
    table = service.get("/api/dashboard/jobs")
    assert table.status_code == 200 and len(table.content) < 20_000, len(table.content)
    assert [j["motion"] for j in table.json()["items"]] == ["walk"] * 5
    detail = service.get(f"/api/jobs/{ids[0]}").json()
    assert detail["config"] == render


def test_the_dashboard_table_names_a_training_runs_motion(service):
    with service.db.session() as s:
        path = "/home/x/motions/humanoid3d_jog.txt"
        lifecycle.create_job(s, "train", {"env": {"kwargs": {"motion": path}}}, max_attempts=1)
        lifecycle.create_job(s, "synthetic", {"steps": 3}, max_attempts=1)
    table = service.get("/api/dashboard/jobs").json()
    assert [j["motion"] for j in table["items"]] == [None, "jog"]


def test_a_checkpoint_download_is_streamed_a_chunk_at_a_time(service):
    data = os.urandom(24 << 20)
    with service.db.session() as s:
        job = lifecycle.create_job(s, "synthetic", {}, max_attempts=1)
        ckpt = Checkpoint(
            job_id=job.id,
            step=5,
            seq=1,
            filename="ckpt_00000005.pt",
            size=len(data),
            sha256=hashlib.sha256(data).hexdigest(),
            data=data,
        )
        s.add(ckpt)
        s.flush()
        url = f"/api/checkpoints/{ckpt.id}/download"
    digest = hashlib.sha256()
    tracemalloc.start()
    try:
        with service.client.stream("GET", url, headers=service.auth) as r:
            assert r.status_code == 200
            assert r.headers["content-length"] == str(24 << 20)
            for chunk in r.iter_bytes():
                digest.update(chunk)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert digest.hexdigest() == ckpt.sha256
    assert peak < 8 << 20, f"the download took {peak >> 20} MiB of memory at its peak"


def test_an_idempotency_key_reused_with_another_body_is_422(service):
    key = {"Idempotency-Key": "run-9"}
    first = service.post("/api/jobs", {"kind": "synthetic", "config": {"steps": 3}}, headers=key)
    assert first.status_code == 201, first.text
    other = service.post("/api/jobs", {"kind": "synthetic", "config": {"steps": 4}}, headers=key)
    assert other.status_code == 422, other.text
    (err,) = other.json()["detail"]
    assert err["loc"] == ["header", "idempotency-key"]
    assert f"job {first.json()['id']}" in err["msg"] and "another body" in err["msg"]
    renamed = {"kind": "synthetic", "config": {"steps": 3}, "name": "x"}
    assert service.post("/api/jobs", renamed, headers=key).status_code == 422
    again = service.post("/api/jobs", {"kind": "synthetic", "config": {"steps": 3}}, headers=key)
    assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
    assert jobs(service) == 1


def test_a_motion_with_an_integer_beyond_any_float_is_422(service):
    text = motion_path("walk").read_text().replace("0.0333320000", "1" + "0" * 400, 1)
    r = service.post("/api/motions", files={"file": ("big.txt", text.encode())})
    assert r.status_code == 422, r.text
    assert (
        r.json()["detail"] == "big.txt: Frames[0][0]: an integer of 401 digits is beyond any float"
    )
    with service.db.session() as s:
        assert s.scalar(select(func.count(MotionUpload.id))) == 0


def test_a_warm_start_path_too_long_to_look_up_is_422_at_the_field(service):
    config = {"warm_start": {"policy": "a" * 4096}}
    r = service.post("/api/jobs", {"kind": "train", "config": config})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "config", "warm_start", "policy"]
    assert jobs(service) == 0


def test_an_evaluate_name_too_long_for_a_file_is_422_at_the_field(service):
    config = {"source": "policy:walk", "name": "a" * 300}
    r = service.post("/api/jobs", {"kind": "evaluate", "config": config})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "config", "name"]
    assert jobs(service) == 0


def test_a_list_of_behaviour_references_is_checked_for_the_job_kind(service):
    """Each `job:ID` or `checkpoint:ID` of the list form must be of a train job, as the
    single `job:ID` must."""
    with service.db.session() as s:
        job = lifecycle.create_job(s, "synthetic", {}, max_attempts=1)
        ckpt = Checkpoint(
            job_id=job.id, step=5, seq=1, filename="ckpt_5.pt", size=1, sha256="0" * 64, data=b"x"
        )
        s.add(ckpt)
        s.flush()
        job_id, ckpt_id = job.id, ckpt.id
    before = jobs(service)
    for behaviour in ([f"job:{job_id}"], ["policy:walk", f"checkpoint:{ckpt_id}"]):
        r = service.post("/api/jobs", {"kind": "dataset", "config": {"behaviour": behaviour}})
        assert r.status_code == 422, r.text
        (err,) = r.json()["detail"]
        assert err["loc"] == ["body", "config", "behaviour", len(behaviour) - 1]
        assert f"job {job_id} is a 'synthetic' job" in err["msg"] and "'train'" in err["msg"]
    assert jobs(service) == before


def test_the_home_and_database_are_private_from_creation(tmp_path):
    settings = Settings(home=tmp_path / "home")
    db = Database(settings.db_url)
    db.migrate()
    db.dispose()
    assert stat.S_IMODE((tmp_path / "home").stat().st_mode) == 0o700
    for name in ("mimiclab.db", "mimiclab.db-wal", "mimiclab.db-shm"):
        path = tmp_path / "home" / name
        if path.exists() or name == "mimiclab.db":
            assert stat.S_IMODE(path.stat().st_mode) == 0o600, name
    broker_only = Settings(home=tmp_path / "other")
    assert JobQueue(broker_only).app  # makes the broker's folder, before any database
    assert stat.S_IMODE((tmp_path / "other").stat().st_mode) == 0o700


def test_json_problem_is_still_none_for_ordinary_numbers(service):
    body = json.dumps({"kind": "synthetic", "config": {"steps": 3, "lr": 1.5e-3}})
    assert post_raw(service, body).status_code == 201
