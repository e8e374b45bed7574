"""Live metric streams (SSE) fed by one database poll per job, however many streams follow it.

A job's open streams share one poller task: every `sse_poll_s` it reads the job's state and
its rows after its cursor and hands the batch to each stream. A batch says which rows it
follows (`start`), so a stream that began behind the poller (`after`, Last-Event-ID) or fell
behind it (a client too slow for QUEUE_BATCHES batches, whose oldest are dropped) reads the
rows in between itself: each stream still gets exactly the rows after its own cursor.

One task checks the tokens of all open streams every TOKEN_CHECK_S and closes the streams of a
token revoked meanwhile (the token is only looked up when a request starts). A token may hold
at most `sse_max_streams_per_token` open streams of this process; beyond, TooManyStreams (429).
"""

import asyncio
import logging
from collections import Counter, deque
from dataclasses import dataclass

from anyio import to_thread
from fastapi.responses import StreamingResponse
from sqlalchemy import func, select
from sqlalchemy.exc import OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.types import Receive, Scope, Send

from backend.db import Database
from backend.models import ApiToken, Job, Metric

log = logging.getLogger("mimiclab.api")
STREAM_BATCH = 1000  # rows per read
TOKEN_CHECK_S = 0.5  # a revoked token's streams end within about this
QUEUE_BATCHES = 64  # batches a stream may lag behind before it catches up from the database

Row = tuple[int, str, int, float, float]  # id, name, step, wall_time, value


@dataclass(frozen=True)
class Batch:
    start: int  # the rows are those after this row id (up to `end`)
    end: int
    state: str | None  # the job's state, read before the rows; None: the job is gone
    rows: list[Row]
    complete: bool  # fewer rows than a full read: none were left waiting


class StreamClosed(Exception):
    """The stream was closed by the server (its token was revoked)."""


class TooManyStreams(Exception):
    def __init__(self, limit: int):
        super().__init__(f"this token has {limit} live streams open, the limit; close one first")


def read_rows(
    db: Database, job_id: int, names: list[str] | None, after: int, upto: int | None = None
) -> tuple[str | None, list[Row]]:
    """The job's state, then up to STREAM_BATCH rows after `after` (and at most `upto`)."""
    with db.read_session() as s:
        # state first: a terminal state read here means every row is already visible below
        state = s.scalar(select(Job.state).where(Job.id == job_id))
        cond = [Metric.job_id == job_id, Metric.id > after]
        if upto is not None:
            cond.append(Metric.id <= upto)
        if names:
            cond.append(Metric.name.in_(names))
        rows = s.execute(
            select(Metric.id, Metric.name, Metric.step, Metric.wall_time, Metric.value)
            .where(*cond)
            .order_by(Metric.id)
            .limit(STREAM_BATCH)
        ).all()
    return state, [tuple(r) for r in rows]


def newest_row(db: Database, job_id: int) -> int:
    with db.read_session() as s:
        return s.scalar(select(func.max(Metric.id)).where(Metric.job_id == job_id)) or 0


def valid_tokens(db: Database, ids: list[int]) -> set[int]:
    with db.read_session() as s:
        query = select(ApiToken.id).where(ApiToken.id.in_(ids), ApiToken.revoked_at.is_(None))
        return set(s.scalars(query))


class Stream:
    """One client's subscription to a job's batches."""

    def __init__(self, token_id: int, job_id: int):
        self.token_id, self.job_id = token_id, job_id
        self.batches: deque[Batch] = deque(maxlen=QUEUE_BATCHES)
        self.fed = False  # has it had a batch yet (its first tells it the state)?
        self.closed = False
        self._wake = asyncio.Event()

    def put(self, batch: Batch) -> None:
        self.batches.append(batch)
        self.fed = True
        self._wake.set()

    def close(self) -> None:
        self.closed = True
        self._wake.set()

    async def next(self, timeout_s: float) -> Batch | None:
        """The next batch; None after timeout_s without one; StreamClosed once closed."""
        if not self.batches and not self.closed:
            self._wake.clear()
            try:
                await asyncio.wait_for(self._wake.wait(), timeout_s)
            except TimeoutError:
                return None
        if self.closed:
            raise StreamClosed
        return self.batches.popleft()


class StreamHub:
    def __init__(self, db: Database, poll_s: float, max_per_token: int):
        self.db, self.poll_s, self.max_per_token = db, poll_s, max_per_token
        self._loop: asyncio.AbstractEventLoop | None = None

    def _bind(self) -> None:
        loop = asyncio.get_running_loop()
        if self._loop is not loop:  # (a test client may run each request in a new loop)
            self._loop = loop
            self.streams: dict[int, set[Stream]] = {}  # job id -> its open streams
            self.pollers: dict[int, asyncio.Task] = {}
            self.per_token: Counter[int] = Counter()
            self.checker: asyncio.Task | None = None

    def open(self, token_id: int, job_id: int) -> Stream:
        self._bind()
        if self.per_token[token_id] >= self.max_per_token:
            raise TooManyStreams(self.max_per_token)
        stream = Stream(token_id, job_id)
        self.per_token[token_id] += 1
        self.streams.setdefault(job_id, set()).add(stream)
        if job_id not in self.pollers:
            self.pollers[job_id] = asyncio.create_task(self._poll(job_id))
        if self.checker is None or self.checker.done():
            self.checker = asyncio.create_task(self._check_tokens())
        return stream

    def close(self, stream: Stream) -> None:
        self._bind()
        streams = self.streams.get(stream.job_id, set())
        if stream not in streams:
            return
        streams.discard(stream)
        if not streams:
            del self.streams[stream.job_id]  # its poller ends after its current read
        self.per_token[stream.token_id] -= 1
        if self.per_token[stream.token_id] <= 0:
            del self.per_token[stream.token_id]

    async def _poll(self, job_id: int) -> None:
        cursor, last_state = None, None
        try:
            while self.streams.get(job_id):
                try:
                    if cursor is None:
                        cursor = await to_thread.run_sync(newest_row, self.db, job_id)
                    state, rows = await to_thread.run_sync(read_rows, self.db, job_id, None, cursor)
                except (OperationalError, PoolTimeout) as e:  # restarting: the streams wait
                    log.warning("live stream of job %s: %s; retrying", job_id, type(e).__name__)
                    await asyncio.sleep(self.poll_s)
                    continue
                end = rows[-1][0] if rows else cursor
                batch = Batch(cursor, end, state, rows, complete=len(rows) < STREAM_BATCH)
                cursor, changed = end, rows or state != last_state
                last_state = state
                for stream in list(self.streams.get(job_id, ())):
                    if changed or not stream.fed:
                        stream.put(batch)
                if batch.complete:
                    await asyncio.sleep(self.poll_s)
        except Exception:  # the streams end; their clients resume with Last-Event-ID
            log.exception("live stream poller of job %s failed", job_id)
            for stream in self.streams.get(job_id, ()):
                stream.close()
        finally:
            if self.pollers.get(job_id) is asyncio.current_task():
                del self.pollers[job_id]

    async def _check_tokens(self) -> None:
        while self.per_token:
            await asyncio.sleep(TOKEN_CHECK_S)
            ids = list(self.per_token)
            if not ids:
                return
            try:
                valid = await to_thread.run_sync(valid_tokens, self.db, ids)
            except (OperationalError, PoolTimeout):
                continue  # the database is away; requests cannot check tokens either
            for streams in self.streams.values():
                for stream in streams:
                    if stream.token_id not in valid:
                        stream.close()


class LiveResponse(StreamingResponse):
    """An SSE response that gives its stream back to the hub however it ends, even when the
    client left before the first event (an unstarted generator runs no `finally`)."""

    media_type = "text/event-stream"

    def __init__(self, content, hub: StreamHub, stream: Stream):
        headers = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
        super().__init__(content, headers=headers)
        self.hub, self.stream = hub, stream

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            self.hub.close(self.stream)
