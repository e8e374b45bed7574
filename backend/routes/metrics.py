"""Metrics: names, downsampled series, and the live stream (Server-Sent Events, fanned out
from one poll per job by backend/streams.py).

The stream's event id is the metric row id; a client reconnecting with Last-Event-ID gets
exactly the rows after it. A resumed run re-logs the steps after its checkpoint as new rows
(the rows past the checkpoint were deleted), so a client keys points by (name, step).
"""

import json
from typing import Annotated

from fastapi import APIRouter, Depends, Header, HTTPException, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse
from sqlalchemy import func, select

from backend.auth import require_token
from backend.db import Database
from backend.deps import AppSettings, DbSession, job_or_404
from backend.downsample import read_series
from backend.metricstore import ROLLUP_WIDTHS
from backend.models import TERMINAL_STATES, Metric, MetricRollup
from backend.schemas import INT64, MetricNameOut, MetricsOut, RowId
from backend.streams import (
    STREAM_BATCH,
    LiveResponse,
    Row,
    StreamClosed,
    StreamHub,
    TooManyStreams,
    read_rows,
)

router = APIRouter(tags=["metrics"])


def parse_names(names: str | None) -> list[str] | None:
    if not names:
        return None
    out = [n.strip() for n in names.split(",") if n.strip()]
    if any(len(n) > 200 or "\x00" in n for n in out) or len(out) > 100:
        raise HTTPException(422, "names: at most 100 comma-separated names of <= 200 characters")
    return out


@router.get("/jobs/{job_id}/metric-names")
def metric_names(job_id: RowId, s: DbSession) -> list[MetricNameOut]:
    """The job's series: name, points and last step. Names and counts are read off the widest
    rollups (every stored row is rolled up: a few rows per series where counting the rows
    would read a long run's millions), the last step through the (job, name, step) index."""
    job_or_404(s, job_id)
    counts = s.execute(
        select(MetricRollup.name, func.sum(MetricRollup.count))
        .where(MetricRollup.job_id == job_id, MetricRollup.width == ROLLUP_WIDTHS[-1])
        .group_by(MetricRollup.name)
        .order_by(MetricRollup.name)
    ).all()
    last = select(func.max(Metric.step)).where(Metric.job_id == job_id)
    return [
        MetricNameOut(name=n, count=c, last_step=s.scalar(last.where(Metric.name == n)))
        for n, c in counts
    ]


@router.get("/jobs/{job_id}/metrics")
def get_metrics(
    job_id: RowId,
    s: DbSession,
    names: Annotated[str | None, Query(description="comma-separated; default: all")] = None,
    start: Annotated[int | None, Query(ge=-INT64, le=INT64, description="first step")] = None,
    end: Annotated[int | None, Query(ge=-INT64, le=INT64, description="last step")] = None,
    max_points: Annotated[int, Query(ge=1, le=20_000)] = 1000,
) -> MetricsOut:
    job_or_404(s, job_id)
    wanted = parse_names(names)
    if wanted is None:
        wanted = list(s.scalars(select(Metric.name).where(Metric.job_id == job_id).distinct()))
    series = [read_series(s, job_id, n, start, end, max_points) for n in sorted(set(wanted))]
    return MetricsOut(job_id=job_id, series=series)


def _event(row: Row) -> str:
    row_id, name, step, wall, value = row
    data = json.dumps({"name": name, "step": step, "wall_time": wall, "value": value})
    return f"id: {row_id}\nevent: metric\ndata: {data}\n\n"


@router.get(
    "/jobs/{job_id}/metrics/stream",
    response_class=StreamingResponse,
    responses={
        200: {"content": {"text/event-stream": {}}},
        429: {"description": "the token has sse_max_streams_per_token streams open"},
    },
)
async def stream_metrics(
    request: Request,
    job_id: RowId,
    settings: AppSettings,
    token_id: Annotated[int, Depends(require_token)],
    names: Annotated[str | None, Query(description="comma-separated; default: all")] = None,
    after: Annotated[int, Query(ge=0, le=INT64, description="row id to start after")] = 0,
    last_event_id: Annotated[str | None, Header(max_length=20)] = None,
) -> LiveResponse:
    """Events: `metric` (id = row id; data {name, step, wall_time, value}), `state` when the
    job changes state, `end` once it has finished and every row was sent; comments keep the
    connection alive. The stream closes without `end` when its token is revoked."""
    db: Database = request.app.state.db
    hub: StreamHub = request.app.state.streams
    wanted = parse_names(names)
    if last_event_id is not None:
        if not (last_event_id.isascii() and last_event_id.isdigit()):
            raise HTTPException(422, "Last-Event-ID must be a metric row id")
        if int(last_event_id) > INT64:
            raise HTTPException(422, f"Last-Event-ID must be at most {INT64} (a metric row id)")
        after = int(last_event_id)

    def check_job() -> None:
        with db.read_session() as s:
            job_or_404(s, job_id)

    await run_in_threadpool(check_job)  # (not on the event loop: the database may wait)
    try:
        stream = hub.open(token_id, job_id)
    except TooManyStreams as e:
        raise HTTPException(429, str(e), headers={"Retry-After": "5"}) from None
    shown = set(wanted) if wanted else None

    async def events():
        last, last_state = after, None
        try:
            yield "retry: 2000\n\n"
            while True:
                batch = await stream.next(settings.sse_keepalive_s)
                if batch is None:
                    yield ": keep-alive\n\n"
                    continue
                while last < batch.start:  # rows the shared poll began after: read them here
                    _, rows = await run_in_threadpool(
                        read_rows, db, job_id, wanted, last, batch.start
                    )
                    for row in rows:
                        yield _event(row)
                    last = rows[-1][0] if len(rows) == STREAM_BATCH else batch.start
                for row in batch.rows:
                    if row[0] > last and (shown is None or row[1] in shown):
                        yield _event(row)
                last = max(last, batch.end)
                if batch.state != last_state:
                    yield f"event: state\ndata: {json.dumps({'state': batch.state})}\n\n"
                    last_state = batch.state
                if batch.complete and (batch.state in TERMINAL_STATES or batch.state is None):
                    yield "event: end\ndata: {}\n\n"
                    return
        except StreamClosed:
            return

    return LiveResponse(events(), hub, stream)
