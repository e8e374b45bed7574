"""A Redis restarted without persistence loses every queued message; no job is lost: the
running job is stopped with a checkpoint and re-queued (Celery cancels late-acked tasks on
connection loss), and reconciliation re-publishes the queued ones."""

import shutil

import pytest
import redis
from sqlalchemy import select

from backend.models import Metric
from backend.testing import SYNTHETIC, Proc, free_port, pg_database, wait_for


class OwnRedis:
    """A redis-server of this test on its own port (the shared one on 6379 is never touched)."""

    def __init__(self, tmp_path):
        self.port, self.tmp = free_port(), tmp_path
        self.proc: Proc | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        args = ["redis-server", "--port", str(self.port), "--bind", "127.0.0.1"]
        args += ["--save", "", "--appendonly", "no", "--dir", str(self.tmp)]
        self.proc = Proc(args, {}, self.tmp / "redis.log")
        wait_for(self._pong, 10, "redis-server to answer")

    def _pong(self) -> bool:
        try:
            return redis.Redis.from_url(self.url).ping()
        except redis.ConnectionError:
            return False

    def crash(self) -> None:
        self.proc.kill()


@pytest.fixture
def own_redis(tmp_path):
    if shutil.which("redis-server") is None:
        pytest.skip("redis-server is not installed")
    server = OwnRedis(tmp_path)
    server.start()
    yield server
    server.proc.kill()


def test_jobs_survive_a_redis_restart(own_redis, tmp_path, request):
    make_stack = request.getfixturevalue("stack_factory")
    with pg_database() as url:
        stack = make_stack(tmp_path, url, own_redis.url, "mimiclab")
        try:
            stack.start_worker()
            long_job = stack.submit("synthetic", SYNTHETIC)
            stack.wait_state(long_job, {"running"})
            stack.wait_checkpoint(long_job)
            short = [stack.submit("synthetic", {**SYNTHETIC, "steps": 40}) for _ in range(2)]
            assert redis.Redis.from_url(own_redis.url).llen("mimiclab") == 2
            own_redis.crash()
            own_redis.start()
            assert redis.Redis.from_url(own_redis.url).llen("mimiclab") == 0  # all lost
            for job_id in [long_job, *short]:
                job = stack.wait_state(job_id, {"succeeded", "failed", "cancelled"}, 180)
                assert job["state"] == "succeeded", job
                with stack.db.session() as s:
                    steps = s.scalars(
                        select(Metric.step)
                        .where(Metric.job_id == job_id, Metric.name == "loss")
                        .order_by(Metric.step)
                    ).all()
                assert steps == list(range(1, job["config"]["steps"] + 1))
            events = [e["type"] for e in stack.job(long_job)["events"]]
            assert "requeued" in events and "resumed" in events
        finally:
            stack.close()
