"""The supervisor's database retries: an unreachable database is waited for; a value the
database refuses is not (retrying cannot cure it: one diverged run wedged the worker)."""

import math

import pytest
from sqlalchemy.exc import DBAPIError, OperationalError

from backend import lifecycle
from backend.db import Database
from backend.models import Job
from backend.testing import free_port
from worker.ingest import finite_json
from worker.supervisor import retry_db, unavailable


def test_a_refused_value_is_raised_at_once(migrated_pg_url):
    db = Database(migrated_pg_url)
    calls = []

    def store_nan() -> None:
        calls.append(1)
        with db.session() as s:
            job = lifecycle.create_job(s, "synthetic", {}, max_attempts=1)
            job.result = {"loss": math.nan}  # PostgreSQL's JSON has no NaN

    try:
        with pytest.raises(DBAPIError) as e:
            retry_db("store", store_nan)
        assert not unavailable(e.value) and len(calls) == 1
        with db.session() as s:
            assert s.query(Job).filter(Job.result.is_not(None)).count() == 0
    finally:
        db.dispose()


def test_an_unreachable_database_is_retried_until_the_deadline():
    db = Database(f"postgresql+psycopg://postgres@127.0.0.1:{free_port()}/none")  # closed port
    calls = []

    def read() -> None:
        calls.append(1)
        with db.session() as s:
            s.get(Job, 1)

    try:
        with pytest.raises(OperationalError):
            retry_db("read", read, deadline_s=1.0)
        assert len(calls) > 1
    finally:
        db.dispose()


def test_non_finite_numbers_become_null_with_their_paths():
    doc = {"a": 1.0, "b": [0.5, math.inf, {"c": -math.inf}], "d": {"e": math.nan}, "f": "x"}
    clean, paths = finite_json(doc)
    assert clean == {"a": 1.0, "b": [0.5, None, {"c": None}], "d": {"e": None}, "f": "x"}
    assert paths == ["b[1]", "b[2].c", "d.e"]
