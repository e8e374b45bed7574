"""Writing metric rows: batched, de-duplicated by (job, name, step), with step-bucket rollups.

A batch goes into a connection-local staging table (COPY on PostgreSQL), loses the rows
already stored, and then, in one transaction, lands in `metrics` (row ids in batch order: the
live stream's order) and is added to `metric_rollups` at each width in ROLLUP_WIDTHS:
    bucket = floor(step / width);  count, sum(step), sum(wall_time), sum(value), min, max.
A resume deletes the rows past its checkpoint and rebuilds the one bucket it cuts.
"""

from typing import Any

from sqlalchemy import text
from sqlalchemy.orm import Session

from backend.db import Database

ROLLUP_WIDTHS = (64, 4096)
STAGING = (
    "CREATE TEMP TABLE IF NOT EXISTS metrics_staging (seq integer, job_id integer, name text,"
    " step bigint, wall_time double precision, value double precision)"
)
COLUMNS = ("seq", "job_id", "name", "step", "wall_time", "value")


def floordiv(a: str, b: str) -> str:
    """SQL floor division on integers (`/` truncates toward zero on both dialects)."""
    return f"(({a}) - ((({a}) % ({b})) + ({b})) % ({b})) / ({b})"


def _widths_sql() -> str:
    return " UNION ALL ".join(f"SELECT {w} AS width" for w in ROLLUP_WIDTHS)


INSERT_NEW = (
    "INSERT INTO metrics (job_id, name, step, wall_time, value)"
    " SELECT job_id, name, step, wall_time, value FROM metrics_staging WHERE true"
    " ORDER BY seq ON CONFLICT (job_id, name, step) DO NOTHING"
)


def insert_metrics(db: Database, rows: list[dict[str, Any]]) -> None:
    """Store the rows not stored yet (the first of each (job, name, step) wins)."""
    seen: set[tuple] = set()
    batch = []
    for r in rows:
        key = (r["job_id"], r["name"], r["step"])
        if key not in seen:
            seen.add(key)
            batch.append((len(batch), *key, r["wall_time"], r["value"]))
    if not batch:
        return
    with db.session() as s:
        conn = s.connection()
        if not conn.connection.info.get("metrics_staging"):
            s.execute(text(STAGING))
            conn.connection.info["metrics_staging"] = True
        s.execute(text("DELETE FROM metrics_staging"))
        if db.is_sqlite:
            s.execute(
                text("INSERT INTO metrics_staging VALUES (:seq, :job_id, :name, :step, :wall, :v)"),
                [
                    dict(zip(("seq", "job_id", "name", "step", "wall", "v"), b, strict=True))
                    for b in batch
                ],
            )
            # rows already stored leave the batch (an index probe each), then the rest lands
            s.execute(
                text(
                    "DELETE FROM metrics_staging WHERE EXISTS (SELECT 1 FROM metrics m"
                    " WHERE m.job_id = metrics_staging.job_id AND m.name = metrics_staging.name"
                    " AND m.step = metrics_staging.step)"
                )
            )
            s.execute(text(INSERT_NEW))
            s.execute(text(_rollup_insert("metrics_staging", "min", "max")))
            return
        # rows can be re-read from the run's metrics.jsonl, so this commit need not wait for
        # the WAL flush (job transitions still do)
        s.execute(text("SET LOCAL synchronous_commit = off"))
        cur = conn.connection.driver_connection.cursor()
        with cur.copy(f"COPY metrics_staging ({', '.join(COLUMNS)}) FROM STDIN") as copy:
            for b in batch:
                copy.write_row(b)
        # the rollups get exactly the rows the insert took (RETURNING skips the conflicts)
        s.execute(
            text(
                f"WITH ins AS ({INSERT_NEW} RETURNING job_id, name, step, wall_time, value) "
                + _rollup_insert("ins", "LEAST", "GREATEST")
            )
        )


def _rollup_insert(source: str, least: str, greatest: str) -> str:
    bucket = floordiv("step", "w.width")
    return (
        "INSERT INTO metric_rollups (job_id, name, width, bucket, count, sum_step, sum_wall,"
        " sum_value, min_value, max_value)"
        f" SELECT job_id, name, w.width, {bucket}, count(*), sum(step), sum(wall_time),"
        " sum(value), min(value), max(value)"
        f" FROM {source} CROSS JOIN ({_widths_sql()}) AS w WHERE true"
        f" GROUP BY job_id, name, w.width, {bucket}"
        " ON CONFLICT (job_id, name, width, bucket) DO UPDATE SET"
        " count = metric_rollups.count + excluded.count,"
        " sum_step = metric_rollups.sum_step + excluded.sum_step,"
        " sum_wall = metric_rollups.sum_wall + excluded.sum_wall,"
        " sum_value = metric_rollups.sum_value + excluded.sum_value,"
        f" min_value = {least}(metric_rollups.min_value, excluded.min_value),"
        f" max_value = {greatest}(metric_rollups.max_value, excluded.max_value)"
    )


def forget_metrics_after(s: Session, job_id: int, step: int) -> int:
    """Delete a job's rows past `step` (a resume logs them again) and fix its rollups."""
    gone = s.execute(
        text("DELETE FROM metrics WHERE job_id = :j AND step > :step"), {"j": job_id, "step": step}
    ).rowcount
    for width in ROLLUP_WIDTHS:
        s.execute(
            text("DELETE FROM metric_rollups WHERE job_id = :j AND width = :w AND bucket >= :b"),
            {"j": job_id, "w": width, "b": step // width},
        )
    # the buckets the cut falls in, rebuilt from the rows that stay
    for width in ROLLUP_WIDTHS:
        s.execute(
            text(
                "INSERT INTO metric_rollups (job_id, name, width, bucket, count, sum_step,"
                " sum_wall, sum_value, min_value, max_value)"
                " SELECT job_id, name, :w, :b, count(*), sum(step), sum(wall_time), sum(value),"
                " min(value), max(value) FROM metrics"
                " WHERE job_id = :j AND step >= :lo AND step <= :step GROUP BY job_id, name"
            ),
            {
                "j": job_id,
                "w": width,
                "b": step // width,
                "lo": (step // width) * width,
                "step": step,
            },
        )
    return gone
