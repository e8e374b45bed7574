"""API tests in process (TestClient) on SQLite + filesystem broker and PostgreSQL + Redis."""

import uuid
import warnings
from dataclasses import dataclass

import pytest
from sqlalchemy import text

warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")

from fastapi.testclient import TestClient  # noqa: E402

from backend.app import create_app  # noqa: E402
from backend.auth import create_token  # noqa: E402
from backend.db import Database  # noqa: E402
from backend.models import Base  # noqa: E402
from backend.queue import JobQueue  # noqa: E402
from backend.settings import Settings  # noqa: E402
from backend.testing import pg_database, redis_url  # noqa: E402


@pytest.fixture(scope="session")
def pg_url():
    with pg_database() as url:
        Database(url).migrate()
        yield url


@dataclass
class Service:
    settings: Settings
    db: Database
    queue: JobQueue
    client: TestClient
    token: str

    @property
    def auth(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"}

    def get(self, path: str, **kw):
        return self.client.get(path, headers={**self.auth, **kw.pop("headers", {})}, **kw)

    def post(self, path: str, json=None, **kw):
        return self.client.post(
            path, json=json, headers={**self.auth, **kw.pop("headers", {})}, **kw
        )


def make_service(backend: str, tmp_path, pg_url_factory) -> Service:
    if backend == "sqlite":
        settings = Settings(home=tmp_path / "home", allowed_hosts=["testserver"])
    else:
        settings = Settings(
            home=tmp_path / "home",
            database_url=pg_url_factory(),
            broker_url=f"{redis_url()}/11",
            queue=f"mimiclab-test-{uuid.uuid4().hex[:8]}",
            allowed_hosts=["testserver"],
        )
    db = Database(settings.db_url)
    if backend == "sqlite":
        db.migrate()
    else:
        with db.engine.begin() as conn:  # a clean slate per test on the session's database
            names = ", ".join(t.name for t in Base.metadata.sorted_tables)
            conn.execute(text(f"TRUNCATE {names} RESTART IDENTITY CASCADE"))
    queue = JobQueue(settings)
    client = TestClient(create_app(settings, db, queue))
    return Service(settings, db, queue, client, create_token(db, "test"))


@pytest.fixture(params=["sqlite", "postgresql"])
def service(request, tmp_path):
    svc = make_service(request.param, tmp_path, lambda: request.getfixturevalue("pg_url"))
    yield svc
    if request.param == "postgresql":
        with svc.queue.app.connection_for_write() as conn:
            conn.default_channel.queue_delete(svc.settings.queue)
    svc.client.close()
    svc.db.dispose()


@pytest.fixture
def sqlite_service(tmp_path):
    svc = make_service("sqlite", tmp_path, None)
    yield svc
    svc.client.close()
    svc.db.dispose()
