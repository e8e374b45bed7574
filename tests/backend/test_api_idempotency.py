"""Idempotency-Key on submit: a client that timed out repeats its submit with the
same key and gets the first job back (200), stored and queued once."""

from sqlalchemy import func, select

from backend.models import Job

SYNTH = {"kind": "synthetic", "config": {"steps": 3}}


def jobs(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(Job.id)))


def test_a_repeated_key_returns_the_first_job(service):
    first = service.post("/api/jobs", SYNTH, headers={"Idempotency-Key": "run-7"})
    assert first.status_code == 201, first.text
    again = service.post("/api/jobs", SYNTH, headers={"Idempotency-Key": "run-7"})
    assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
    assert jobs(service) == 1 and service.queue.depth() == 1
    other = service.post("/api/jobs", SYNTH, headers={"Idempotency-Key": "run-8"})
    assert other.status_code == 201 and other.json()["id"] != first.json()["id"]
    plain = service.post("/api/jobs", SYNTH)
    assert plain.status_code == 201
    assert jobs(service) == 3 and service.queue.depth() == 3


def test_a_bad_key_is_422_and_stores_nothing(service):
    for key in ("has space", "k" * 201):
        r = service.post("/api/jobs", SYNTH, headers={"Idempotency-Key": key})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["header", "idempotency-key"]
    assert jobs(service) == 0 and service.queue.depth() == 0
