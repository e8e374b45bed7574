"""Live streams against a real server (uvicorn on 127.0.0.1)
and database: the streams of a job share one poll, a token holds a bounded number of them,
and a revoked token's streams are closed by the server while their job runs on. Metric rows
are written as the worker writes them (backend.metricstore)."""

import threading
from dataclasses import dataclass

import httpx
import pytest
import uvicorn
from sqlalchemy import event, select

from backend import lifecycle
from backend.app import create_app
from backend.auth import create_token, revoke_token
from backend.db import Database
from backend.metricstore import insert_metrics
from backend.models import ApiToken, Job, Metric
from backend.testing import SseFollower, free_port, wait_for


@dataclass
class Live:
    url: str
    db: Database
    token: str

    def running_job(self) -> int:
        with self.db.session() as s:
            job_id = lifecycle.create_job(s, "synthetic", {}, max_attempts=1).id
        with self.db.session() as s:
            lifecycle.claim(s, job_id, "w1")
        return job_id

    def log(self, job_id: int, steps, name: str = "loss") -> None:
        rows = [
            {"job_id": job_id, "name": name, "step": k, "wall_time": float(k), "value": k / 2}
            for k in steps
        ]
        insert_metrics(self.db, rows)


@pytest.fixture
def live(service):
    """A factory: the service's app with these settings, served by uvicorn in a thread."""
    servers = []

    def start(**knobs) -> Live:
        settings = service.settings
        settings.allowed_hosts = ["127.0.0.1"]
        defaults = {"sse_poll_s": 0.1, "sse_keepalive_s": 0.3, "sse_max_streams_per_token": 64}
        for key, value in {**defaults, **knobs}.items():
            setattr(settings, key, value)
        app = create_app(settings, service.db, service.queue)
        port = free_port()
        config = uvicorn.Config(
            app, host="127.0.0.1", port=port, log_level="warning", timeout_graceful_shutdown=2
        )
        server = uvicorn.Server(config)
        thread = threading.Thread(target=server.run, daemon=True)
        thread.start()
        servers.append((server, thread))
        wait_for(lambda: server.started, 30, "the server to start")
        return Live(f"http://127.0.0.1:{port}", service.db, service.token)

    yield start
    for server, thread in servers:
        server.should_exit = True
        thread.join(30)


def follower(live: Live, job_id: int, token: str | None = None, **request) -> SseFollower:
    return SseFollower(live.url, token or live.token, job_id, **request)


def opened(f: SseFollower) -> SseFollower:
    assert f.opened.wait(30), "the stream did not answer"
    return f


def test_the_streams_of_a_job_share_one_poll(live):
    """Every stream must look for a row after it was written to send it: with a poll of its
    own each, 30 streams make at least 30 reads per row; sharing one poll, a few."""
    server = live(sse_poll_s=0.2)
    job_id = server.running_job()
    followers = [opened(follower(server, job_id)) for _ in range(30)]
    assert all(f.status == 200 for f in followers)
    server.log(job_id, [0])
    wait_for(lambda: all(f.steps() == [0] for f in followers), 60, "the first row everywhere")
    reads = []

    def count(conn, cursor, statement, params, context, executemany):
        if "FROM metrics" in statement and "metrics.id >" in statement:
            reads.append(statement)

    event.listen(server.db.engine, "before_cursor_execute", count)
    try:
        for step in range(1, 5):
            server.log(job_id, [step])
            wait_for(
                lambda s=step: all(f.steps()[-1:] == [s] for f in followers), 60, f"row {step}"
            )
    finally:
        event.remove(server.db.engine, "before_cursor_execute", count)
    assert all(f.steps() == [0, 1, 2, 3, 4] for f in followers)
    assert len(reads) < 4 * 30 / 2, f"{len(reads)} reads of metric rows for 4 rows"
    for f in followers:
        f.close()


def test_each_stream_gets_exactly_the_rows_after_its_cursor(live):
    """Streams that start behind the shared poll (after=, Last-Event-ID, a names filter) read
    the rows in between themselves, past full batches, and all end once the job has."""
    server = live()
    job_id = server.running_job()
    server.log(job_id, range(2500))
    cursor = follower(server, job_id, params={"after": 0})
    wait_for(lambda: len(cursor.steps()) == 2500, 60, "the backlog")
    with server.db.session() as s:
        row_1199 = s.scalar(select(Metric.id).where(Metric.job_id == job_id, Metric.step == 1199))
    resumed = follower(server, job_id, headers={"Last-Event-ID": str(row_1199)})
    other = follower(server, job_id, params={"names": "other"})
    server.log(job_id, range(2500, 2510))
    server.log(job_id, [7], name="other")
    with server.db.session() as s:
        lifecycle.finish(s, job_id, "w1", "succeeded")
    for f in (cursor, resumed, other):
        assert f.ended.wait(60), "the stream did not end with its job"
        assert f.kinds()[-1] == "end" and ("state", {"state": "succeeded"}) in f.events
    assert cursor.steps() == [*range(2510), 7]
    assert resumed.steps() == [*range(1200, 2510), 7]
    assert other.steps() == [7]


def test_a_token_holds_a_bounded_number_of_streams(live):
    server = live(sse_max_streams_per_token=3)
    job_id = server.running_job()
    held = [opened(follower(server, job_id)) for _ in range(3)]
    assert [f.status for f in held] == [200, 200, 200]
    extra = opened(follower(server, job_id))
    assert extra.status == 429 and extra.retry_after is not None
    other = create_token(server.db, "other")
    mine = opened(follower(server, job_id, token=other))
    assert mine.status == 200  # the limit is per token
    held[0].close()

    def another() -> bool:
        f = opened(follower(server, job_id))
        if f.status != 200:
            return False
        held.append(f)
        return True

    wait_for(another, 30, "a place freed by the stream closed", every=0.2)
    for f in [*held[1:], mine]:
        f.close()


def test_a_revoked_tokens_streams_are_closed_while_the_job_runs(live):
    server = live()
    job_id = server.running_job()
    doomed = create_token(server.db, "doomed")
    gone = [opened(follower(server, job_id, token=doomed)) for _ in range(2)]
    kept = opened(follower(server, job_id))
    server.log(job_id, [0])
    wait_for(lambda: all(f.steps() == [0] for f in [*gone, kept]), 60, "the first row")
    with server.db.session() as s:
        token_id = s.scalar(select(ApiToken.id).where(ApiToken.name == "doomed"))
    revoke_token(server.db, str(token_id))
    for f in gone:
        assert f.ended.wait(30), "the revoked token's stream is still open"
        assert "end" not in f.kinds() and not f.cut  # closed by the server, properly
    with server.db.session() as s:
        assert s.get(Job, job_id).state == "running"
    server.log(job_id, [1])
    wait_for(lambda: kept.steps() == [0, 1], 60, "the next row on the other token's stream")
    assert all(f.steps() == [0] for f in gone)
    r = httpx.get(
        f"{server.url}/api/jobs/{job_id}/metrics/stream",
        headers={"Authorization": f"Bearer {doomed}"},
    )
    assert r.status_code == 401
    kept.close()
