"""FastAPI dependencies: the database session, settings and queue of the running app.

Those that do no I/O are `async def`: FastAPI runs a plain `def` dependency in its thread
pool, and each such hop costs a request more than the lookup itself."""

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from sqlalchemy.orm import Session

from backend.db import Database
from backend.models import Job
from backend.queue import JobQueue
from backend.settings import Settings


async def get_db(request: Request) -> Database:
    return request.app.state.db


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_queue(request: Request) -> JobQueue:
    return request.app.state.queue


def get_session(request: Request) -> Iterator[Session]:
    """GET and HEAD read (no write lock on SQLite); every other method may write."""
    db: Database = request.app.state.db
    sessions = db.read_session if request.method in ("GET", "HEAD") else db.session
    with sessions() as s:
        yield s


# scope="function": the transaction commits before the response is sent, and a streaming
# response holds no session (SQLite would keep its write lock for the whole stream)
DbSession = Annotated[Session, Depends(get_session, scope="function")]
AppSettings = Annotated[Settings, Depends(get_settings)]
Queue = Annotated[JobQueue, Depends(get_queue)]


def job_or_404(s: Session, job_id: int) -> Job:
    job = s.get(Job, job_id)
    if job is None:
        raise HTTPException(404, f"no job {job_id}")
    return job
