"""Engines and sessions for SQLite (embedded) and PostgreSQL, and schema migration.

Sessions are for writing (`session()`) or reading (`read_session()`). On SQLite a writing
transaction takes the write lock up front (BEGIN IMMEDIATE): a deferred one that reads and
then writes fails at once with "database is locked" when another process wrote in between,
where waiting (busy_timeout) would have done. Reading transactions stay deferred, so in WAL
mode they never wait for the writer: the API's GETs do not queue behind one another.
"""

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker

MIGRATIONS = Path(__file__).parent / "migrations"
READ_ONLY = "mimiclab_read_only"  # execution option of the reading engine


def make_engine(url: str, pool_size: int = 20, busy_timeout_s: float = 10.0) -> Engine:
    # the pool is larger than the API's in-flight limit (backend/gate.py), so a request
    # holding a connection never waits for one held by a request waiting for a thread
    pool = {"pool_size": pool_size, "max_overflow": pool_size, "pool_timeout": 10}
    if url.startswith("sqlite"):
        path = url.split(":///", 1)[-1]
        if path and path != ":memory:":
            private_file(Path(path))
        args = {"timeout": busy_timeout_s, "check_same_thread": False}
        engine = create_engine(url, connect_args=args, **pool)
        _configure_sqlite(engine, busy_timeout_s)
        return engine
    return create_engine(url, pool_pre_ping=True, **pool)


def private_file(path: Path) -> None:
    """Create the database file (and its folder, the home by default) for its owner alone:
    it holds every token's digest, config and checkpoint. SQLite gives its -wal and -shm
    files the mode of the database file."""
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.close(os.open(path, os.O_CREAT | os.O_RDWR, 0o600))


def _configure_sqlite(engine: Engine, busy_timeout_s: float) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn, _record) -> None:
        dbapi_conn.isolation_level = None  # we issue BEGIN ourselves, below
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")  # readers never block the writer
        cur.execute(f"PRAGMA busy_timeout={int(busy_timeout_s * 1000)}")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn) -> None:
        read = conn.get_execution_options().get(READ_ONLY, False)
        conn.exec_driver_sql("BEGIN" if read else "BEGIN IMMEDIATE")


class Database:
    """One engine and its session factories (writing and reading)."""

    def __init__(self, url: str, pool_size: int = 20, busy_timeout_s: float = 10.0):
        self.url = url
        self.engine = make_engine(url, pool_size, busy_timeout_s)
        self.sessions = sessionmaker(self.engine, expire_on_commit=False)
        reader = self.engine.execution_options(**{READ_ONLY: True})
        self.read_sessions = sessionmaker(reader, expire_on_commit=False)

    @classmethod
    def from_settings(cls, settings) -> "Database":
        return cls(settings.db_url, settings.db_pool_size, settings.sqlite_busy_timeout_s)

    @property
    def is_sqlite(self) -> bool:
        return self.engine.dialect.name == "sqlite"

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A session that commits on success and rolls back on error (it may also commit
        midway, e.g. before publishing a message about what it wrote)."""
        with self.sessions() as s:
            try:
                yield s
                s.commit()
            except BaseException:
                s.rollback()
                raise

    @contextmanager
    def read_session(self) -> Iterator[Session]:
        """A session for reading only (on SQLite it takes no write lock; do not write)."""
        with self.read_sessions() as s:  # closing ends the transaction; objects stay loaded
            yield s

    def migrate(self) -> None:
        """Bring the schema to the newest Alembic revision."""
        from alembic import command

        command.upgrade(alembic_config(self.url), "head")

    def dispose(self) -> None:
        self.engine.dispose()


def alembic_config(url: str):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg
