"""Alembic migrations build exactly the models' schema on SQLite and PostgreSQL, and undo."""

import threading

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.exc import OperationalError

from backend.db import Database, alembic_config
from backend.models import Base
from backend.testing import pg_database


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_url(request, tmp_path):
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'm.db'}"
    else:
        with pg_database() as url:
            yield url


def test_upgrade_matches_models_and_downgrade_empties(empty_url):
    db = Database(empty_url)
    db.migrate()
    with db.engine.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
    command.downgrade(alembic_config(empty_url), "base")
    assert set(inspect(db.engine).get_table_names()) <= {"alembic_version"}
    db.migrate()  # and back up again
    assert "metrics" in inspect(db.engine).get_table_names()
    db.dispose()


def test_sqlite_runs_in_wal_mode_with_a_busy_timeout(tmp_path):
    db = Database(f"sqlite:///{tmp_path / 'w.db'}")
    with db.engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == 10000
    db.dispose()


def test_sqlite_reads_do_not_wait_for_the_writer(tmp_path):
    """A reading session takes no write lock: it reads while a writer holds the lock (with
    BEGIN IMMEDIATE for reads it would wait out the busy timeout and fail)."""
    db = Database(f"sqlite:///{tmp_path / 'w.db'}", busy_timeout_s=0.5)
    db.migrate()
    locked, read_done = threading.Event(), threading.Event()

    def writer():
        with db.session() as s:
            s.execute(
                text(
                    "INSERT INTO experiments (name, tags, notes, created_at) "
                    "VALUES ('held', '[]', '', '2026-01-01')"
                )
            )
            locked.set()
            read_done.wait(30)

    t = threading.Thread(target=writer)
    t.start()
    locked.wait(30)
    try:
        with db.read_session() as s:
            assert s.execute(text("SELECT count(*) FROM experiments")).scalar() == 0
        with pytest.raises(OperationalError, match="locked"), db.session() as s:
            s.execute(text("SELECT 1"))  # a writing session does wait, and here times out
    finally:
        read_done.set()
        t.join()
    with db.read_session() as s:
        assert s.execute(text("SELECT count(*) FROM experiments")).scalar() == 1
    db.dispose()
