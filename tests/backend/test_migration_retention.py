"""Migration 0003 (checkpoint retention) on a database holding checkpoints from before it:
upgrade numbers them by step within their job, downgrade takes the columns away and keeps the
rows, on SQLite and PostgreSQL."""

import pytest
from alembic import command
from sqlalchemy import inspect, text

from backend.db import Database, alembic_config
from backend.testing import pg_database


@pytest.fixture(params=["sqlite", "postgresql"])
def url(request, tmp_path):
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'm.db'}"
    else:
        with pg_database() as u:
            yield u


def checkpoint_columns(db: Database) -> set[str]:
    return {c["name"] for c in inspect(db.engine).get_columns("checkpoints")}


def test_upgrade_numbers_old_checkpoints_and_downgrade_keeps_them(url):
    cfg = alembic_config(url)
    command.upgrade(cfg, "0002")
    db = Database(url)
    with db.engine.begin() as conn:
        for job_id in (1, 2):
            conn.execute(
                text(
                    "INSERT INTO jobs (id, kind, config, state, created_at, attempts, "
                    "max_attempts, cancel_requested) VALUES "
                    "(:id, 'train', '{}', 'succeeded', CURRENT_TIMESTAMP, 1, 3, false)"
                ),
                {"id": job_id},
            )
        for job_id, step in ((1, 30), (1, 10), (1, 20), (2, 5)):
            conn.execute(
                text(
                    "INSERT INTO checkpoints (id, job_id, step, filename, size, sha256, data, "
                    "created_at) VALUES (:id, :job, :step, :name, 1, 'x', :data, "
                    "CURRENT_TIMESTAMP)"
                ),
                {
                    "id": f"{job_id}{step:031d}",
                    "job": job_id,
                    "step": step,
                    "name": f"ckpt_{step:08d}.pt",
                    "data": b"w",
                },  # fmt: skip
            )
    assert "seq" not in checkpoint_columns(db)

    command.upgrade(cfg, "0003")
    with db.engine.connect() as conn:
        rows = conn.execute(
            text("SELECT job_id, step, seq, eval_value FROM checkpoints ORDER BY job_id, step")
        ).all()
    assert [tuple(r) for r in rows] == [
        (1, 10, 1, None),
        (1, 20, 2, None),
        (1, 30, 3, None),
        (2, 5, 1, None),
    ]

    command.downgrade(cfg, "0002")
    assert not {"seq", "eval_value"} & checkpoint_columns(db)
    with db.engine.connect() as conn:
        assert conn.execute(text("SELECT COUNT(*) FROM checkpoints")).scalar() == 4
        data = conn.execute(text("SELECT data FROM checkpoints WHERE step = 5")).scalar()
        assert bytes(data) == b"w"
    command.upgrade(cfg, "head")
    assert {"seq", "eval_value"} <= checkpoint_columns(db)
    db.dispose()
