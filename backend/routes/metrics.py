"""Metrics: names, downsampled series, and the live stream (Server-Sent Events).

The stream's event id is the metric row id; a client reconnecting with Last-Event-ID gets
exactly the rows after it. A resumed run re-logs the steps after its checkpoint as new rows
(the rows past the checkpoint were deleted), so a client keys points by (name, step).
"""

import asyncio
import json
import time
from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse
from sqlalchemy import func, select

from backend.db import Database
from backend.deps import AppSettings, DbSession, job_or_404
from backend.downsample import read_series
from backend.models import TERMINAL_STATES, Job, Metric
from backend.schemas import INT64, MetricNameOut, MetricsOut, RowId

router = APIRouter(tags=["metrics"])
STREAM_BATCH = 1000


def parse_names(names: str | None) -> list[str] | None:
    if not names:
        return None
    out = [n.strip() for n in names.split(",") if n.strip()]
    if any(len(n) > 200 or "\x00" in n for n in out) or len(out) > 100:
        raise HTTPException(422, "names: at most 100 comma-separated names of <= 200 characters")
    return out


@router.get("/jobs/{job_id}/metric-names")
def metric_names(job_id: RowId, s: DbSession) -> list[MetricNameOut]:
    job_or_404(s, job_id)
    rows = s.execute(
        select(Metric.name, func.count(), func.max(Metric.step))
        .where(Metric.job_id == job_id)
        .group_by(Metric.name)
        .order_by(Metric.name)
    ).all()
    return [MetricNameOut(name=n, count=c, last_step=m) for n, c, m in rows]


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


def _poll(db: Database, job_id: int, names: list[str] | None, after: int):
    with db.read_session() as s:
        # state first: a terminal state read here means every row is already visible below
        state = s.scalar(select(Job.state).where(Job.id == job_id))
        cond = [Metric.job_id == job_id, Metric.id > after]
        if names:
            cond.append(Metric.name.in_(names))
        rows = s.execute(
            select(Metric.id, Metric.name, Metric.step, Metric.wall_time, Metric.value)
            .where(*cond)
            .order_by(Metric.id)
            .limit(STREAM_BATCH)
        ).all()
    return state, rows


@router.get(
    "/jobs/{job_id}/metrics/stream",
    response_class=StreamingResponse,
    responses={200: {"content": {"text/event-stream": {}}}},
)
async def stream_metrics(
    request: Request,
    job_id: RowId,
    settings: AppSettings,
    names: Annotated[str | None, Query(description="comma-separated; default: all")] = None,
    after: Annotated[int, Query(ge=0, le=INT64, description="row id to start after")] = 0,
    last_event_id: Annotated[str | None, Header(max_length=20)] = None,
) -> StreamingResponse:
    """Events: `metric` (id = row id; data {name, step, wall_time, value}), `state` when the
    job changes state, `end` once it has finished and every row was sent; comments keep the
    connection alive."""
    db: Database = request.app.state.db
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

    async def events():
        last, last_state = after, None
        quiet_since = time.monotonic()
        yield "retry: 2000\n\n"
        while not await request.is_disconnected():
            state, rows = await run_in_threadpool(_poll, db, job_id, wanted, last)
            for row_id, name, step, wall, value in rows:
                data = json.dumps({"name": name, "step": step, "wall_time": wall, "value": value})
                yield f"id: {row_id}\nevent: metric\ndata: {data}\n\n"
                last = row_id
            if state != last_state:
                yield f"event: state\ndata: {json.dumps({'state': state})}\n\n"
                last_state = state
            if rows:
                quiet_since = time.monotonic()
                if len(rows) == STREAM_BATCH:
                    continue  # more are waiting
            elif state in TERMINAL_STATES or state is None:
                yield "event: end\ndata: {}\n\n"
                return
            elif time.monotonic() - quiet_since > settings.sse_keepalive_s:
                yield ": keep-alive\n\n"
                quiet_since = time.monotonic()
            await asyncio.sleep(settings.sse_poll_s)

    headers = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    return StreamingResponse(events(), media_type="text/event-stream", headers=headers)
