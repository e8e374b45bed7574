"""Workers: their heartbeat, state and running jobs."""

from datetime import timedelta

from fastapi import APIRouter
from sqlalchemy import select

from backend.deps import AppSettings, DbSession
from backend.models import RUNNING, Job, Worker, utcnow
from backend.schemas import WorkerOut

router = APIRouter(tags=["workers"])


@router.get("/workers")
def list_workers(s: DbSession, settings: AppSettings) -> list[WorkerOut]:
    """A worker whose heartbeat is stale is shown offline, whatever its row last said (a
    worker killed outright never says so itself)."""
    stale = utcnow() - timedelta(seconds=settings.heartbeat_stale_s)
    running: dict[str, list[int]] = {}
    for job_id, worker_id in s.execute(
        select(Job.id, Job.worker_id).where(Job.state == RUNNING).order_by(Job.id)
    ):
        running.setdefault(worker_id, []).append(job_id)
    return [
        WorkerOut(
            id=w.id,
            hostname=w.hostname,
            pid=w.pid,
            state=w.state if w.heartbeat_at >= stale else "offline",
            concurrency=w.concurrency,
            started_at=w.started_at,
            heartbeat_at=w.heartbeat_at,
            running_jobs=running.get(w.id, []),
            queues=(w.queues or "cpu").split(","),
            device=w.device,
            memory_bytes=w.memory_bytes,
        )
        for w in s.scalars(select(Worker).order_by(Worker.heartbeat_at.desc()))
    ]
