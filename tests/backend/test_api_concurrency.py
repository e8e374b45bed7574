"""The API over a real socket under concurrent requests, in both modes: a burst
of reads and submits at once is answered in full, each submit stored exactly once, same-name
races end in one 201 and 409s, and liveness answers while the burst is in flight. (The
200-concurrency sweep with timings is bench/load.py.)"""

import asyncio
import threading
from collections import Counter

import httpx
import pytest
import uvicorn
from sqlalchemy import select

from backend.app import create_app
from backend.models import Job
from backend.testing import free_port, wait_for
from mimic.motion import motion_path


class LiveServer:
    def __init__(self, svc):
        self.port = free_port()
        settings = svc.settings.model_copy(update={"allowed_hosts": ["127.0.0.1"]})
        app = create_app(settings, svc.db, svc.queue)
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        wait_for(lambda: self.server.started, 30, "uvicorn to start")
        self.url = f"http://127.0.0.1:{self.port}"
        self.auth = svc.auth

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(30)


@pytest.fixture
def live(service):
    server = LiveServer(service)
    yield server
    server.stop()


async def gather_requests(live, requests: list[tuple[str, str, dict]]) -> list[httpx.Response]:
    limits = httpx.Limits(max_connections=len(requests) + 5)
    async with httpx.AsyncClient(
        base_url=live.url, headers=live.auth, timeout=120, limits=limits
    ) as client:
        return await asyncio.gather(*(client.request(m, u, **kw) for m, u, kw in requests))


def test_sixty_reads_twenty_submits_and_uploads_at_once(live, service):
    for i in range(10):  # something to list
        service.post("/api/jobs", {"kind": "synthetic", "config": {}, "name": f"seed-{i}"})
    reads = [("GET", "/api/jobs", {}) for _ in range(60)]
    submits = [
        ("POST", "/api/jobs", {"json": {"kind": "synthetic", "config": {}, "name": f"burst-{i}"}})
        for i in range(20)
    ]
    walk = motion_path("walk").read_bytes()
    uploads = [
        ("POST", "/api/motions", {"files": {"file": (f"up{i}.txt", walk)}}) for i in range(5)
    ]
    health: list[int] = []
    done = threading.Event()

    def probe():  # liveness must answer while the burst is in flight
        with httpx.Client(base_url=live.url, timeout=120) as c:
            while not done.is_set():
                health.append(c.get("/api/health").status_code)

    t = threading.Thread(target=probe)
    t.start()
    try:
        responses = asyncio.run(gather_requests(live, reads + submits + uploads))
    finally:
        done.set()
        t.join()
    assert Counter(r.status_code for r in responses[:60]) == {200: 60}
    assert Counter(r.status_code for r in responses[60:80]) == {201: 20}
    assert Counter(r.status_code for r in responses[80:]) == {201: 5}
    assert health and set(health) == {200}
    with service.db.session() as s:
        names = s.scalars(select(Job.name).where(Job.name.startswith("burst-"))).all()
    assert Counter(names) == {f"burst-{i}": 1 for i in range(20)}
    ids = {r.json()["id"] for r in responses[60:80]}
    assert len(ids) == 20


def test_same_name_races_are_one_201_and_409s(live, service):
    walk = motion_path("walk").read_bytes()
    experiments = [("POST", "/api/experiments", {"json": {"name": "race"}}) for _ in range(12)]
    uploads = [("POST", "/api/motions", {"files": {"file": ("race.txt", walk)}}) for _ in range(8)]
    responses = asyncio.run(gather_requests(live, experiments + uploads))
    assert Counter(r.status_code for r in responses[:12]) == {201: 1, 409: 11}
    assert Counter(r.status_code for r in responses[12:]) == {201: 1, 409: 7}
    assert all("exists already" in r.json()["detail"] for r in responses if r.status_code == 409)


def test_same_idempotency_key_at_once_stores_one_job(live, service):
    body = {"kind": "synthetic", "config": {}}
    submits = [
        ("POST", "/api/jobs", {"json": body, "headers": {"Idempotency-Key": "k-123"}})
        for _ in range(12)
    ]
    responses = asyncio.run(gather_requests(live, submits))
    assert {r.status_code for r in responses} <= {200, 201}
    assert [r.status_code for r in responses].count(201) == 1
    assert len({r.json()["id"] for r in responses}) == 1
    with service.db.session() as s:
        assert s.scalars(select(Job.id)).all() == [responses[0].json()["id"]]
