"""Service-level tests: real worker processes, real Redis and PostgreSQL, `mimiclab serve`."""

import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import redis

warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")

from fastapi.testclient import TestClient  # noqa: E402

from backend.app import create_app  # noqa: E402
from backend.auth import create_token  # noqa: E402
from backend.db import Database  # noqa: E402
from backend.models import Job  # noqa: E402
from backend.queue import JobQueue  # noqa: E402
from backend.settings import Settings  # noqa: E402
from backend.testing import (  # noqa: E402
    Proc,
    pg_database,
    redis_url,
    service_env,
    start_worker,
    wait_for,
)


@dataclass
class Stack:
    """An API in process and workers as subprocesses, sharing a database and a broker."""

    home: Path
    env: dict
    settings: Settings
    db: Database
    client: TestClient
    token: str
    workers: list[Proc] = field(default_factory=list)

    @property
    def auth(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"}

    def start_worker(self) -> Proc:
        proc = start_worker(self.env, self.home / f"worker{len(self.workers)}.log")
        self.workers.append(proc)
        return proc

    def submit(self, kind: str, config: dict) -> int:
        r = self.client.post("/api/jobs", json={"kind": kind, "config": config}, headers=self.auth)
        assert r.status_code == 201, r.text
        return r.json()["id"]

    def job(self, job_id: int) -> dict:
        return self.client.get(f"/api/jobs/{job_id}", headers=self.auth).json()

    def wait_state(self, job_id: int, states: set[str], timeout: float = 120) -> dict:
        try:
            return wait_for(
                lambda: (j := self.job(job_id))["state"] in states and j,
                timeout,
                f"job {job_id} to reach {states}",
                every=0.1,
            )
        except TimeoutError:
            logs = "\n".join(w.tail() for w in self.workers)
            raise AssertionError(f"job {job_id}: {self.job(job_id)}\n{logs}") from None

    def wait_checkpoint(self, job_id: int, timeout: float = 60) -> int:
        def step():
            with self.db.session() as s:
                return s.get(Job, job_id).checkpoint_step

        return wait_for(step, timeout, f"a checkpoint of job {job_id}")

    def close(self) -> None:
        for w in self.workers:
            w.stop()
        self.client.close()
        self.db.dispose()


def make_stack(home: Path, database_url: str, broker_url: str, queue: str) -> Stack:
    env = service_env(home, database_url, broker_url, queue=queue)
    settings = Settings(
        home=home,
        database_url=database_url,
        broker_url=broker_url,
        queue=queue,
        allowed_hosts=["testserver"],
    )
    db = Database(settings.db_url)
    db.migrate()
    client = TestClient(create_app(settings, db, JobQueue(settings)))
    return Stack(home, env, settings, db, client, create_token(db, "e2e"))


@pytest.fixture
def stack_factory():
    return make_stack


@pytest.fixture
def redis_pg_stack(tmp_path):
    queue = f"mimiclab-e2e-{uuid.uuid4().hex[:8]}"
    with pg_database() as url:
        stack = make_stack(tmp_path, url, f"{redis_url()}/12", queue)
        yield stack
        stack.close()
    redis.Redis.from_url(f"{redis_url()}/12").delete(queue)
