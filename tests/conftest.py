import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_terminal_summary(terminalreporter):
    """Name the PostgreSQL and Redis the run used: its own throwaway servers unless
    MIMICLAB_TEST_PG / MIMICLAB_TEST_REDIS named others (backend/testing.py)."""
    # imported at the end, so a run of engine tests alone loads no service code while it runs
    from backend.testing import session_servers

    for line in session_servers():
        terminalreporter.write_line(f"test servers: {line}")


@pytest.fixture(scope="session")
def migrated_pg_url():
    """A migrated database on the run's PostgreSQL, shared by the tests that take `db`."""
    from backend.db import Database
    from backend.testing import pg_database

    with pg_database() as url:
        Database(url).migrate()
        yield url


@pytest.fixture(params=["sqlite", "postgresql"])
def db(request, tmp_path):
    """A migrated database per test, on SQLite and on PostgreSQL (emptied between tests)."""
    from sqlalchemy import text

    from backend.db import Database
    from backend.models import Base

    if request.param == "sqlite":
        database = Database(f"sqlite:///{tmp_path / 'w.db'}")
        database.migrate()
    else:
        database = Database(request.getfixturevalue("migrated_pg_url"))
        with database.engine.begin() as conn:
            names = ", ".join(t.name for t in Base.metadata.sorted_tables)
            conn.execute(text(f"TRUNCATE {names} RESTART IDENTITY CASCADE"))
    yield database
    database.dispose()
