"""Worker tests: a migrated database per test on SQLite and on PostgreSQL."""

import pytest
from sqlalchemy import text

from backend.db import Database
from backend.models import Base
from backend.testing import pg_database


@pytest.fixture(scope="session")
def worker_pg_url():
    with pg_database() as url:
        Database(url).migrate()
        yield url


@pytest.fixture(params=["sqlite", "postgresql"])
def db(request, tmp_path):
    if request.param == "sqlite":
        database = Database(f"sqlite:///{tmp_path / 'w.db'}")
        database.migrate()
    else:
        database = Database(request.getfixturevalue("worker_pg_url"))
        with database.engine.begin() as conn:
            names = ", ".join(t.name for t in Base.metadata.sorted_tables)
            conn.execute(text(f"TRUNCATE {names} RESTART IDENTITY CASCADE"))
    yield database
    database.dispose()
