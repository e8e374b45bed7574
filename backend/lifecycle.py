"""The job state machine, shared by the API and the workers.

queued -> running -> succeeded | failed | cancelled, and running -> queued when a run is
interrupted (worker lost, shutdown, broker lost). Every transition is one conditional UPDATE,
so two workers or reconcilers racing on the same job cannot both win.
"""

from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from backend.models import (
    CANCELLED,
    FAILED,
    QUEUED,
    RUNNING,
    SUCCEEDED,
    TERMINAL_STATES,
    Job,
    JobEvent,
    Worker,
    utcnow,
)
from backend.ownership import is_worker_process


class TransitionError(Exception):
    """A request the job's current state does not allow (HTTP 409)."""


def add_event(s: Session, job_id: int, type_: str, message: str = "", attempt: int = 0) -> None:
    s.add(JobEvent(job_id=job_id, type=type_, message=message, attempt=attempt))


def create_job(
    s: Session,
    kind: str,
    config: dict[str, Any],
    *,
    max_attempts: int,
    name: str | None = None,
    experiment_id: int | None = None,
    source_job_id: int | None = None,
    idempotency_key: str | None = None,
    idempotency_digest: str | None = None,
) -> Job:
    job = Job(
        idempotency_key=idempotency_key,
        idempotency_digest=idempotency_digest,
        kind=kind,
        config=config,
        name=name,
        experiment_id=experiment_id,
        max_attempts=max_attempts,
        source_job_id=source_job_id,
        state=QUEUED,
        enqueued_at=utcnow(),
    )
    s.add(job)
    s.flush()
    add_event(s, job.id, "submitted", f"{kind} job")
    return job


# Sending a job's message: every transition into `queued` stamps enqueued_at (the message
# is on its way; a reconciler must not send a second one), the sender publishes after its
# commit and clears the stamp if the broker refused, so that reconciliation sends it later.


def mark_unsent(s: Session, job_ids: list[int]) -> None:
    s.execute(update(Job).where(Job.id.in_(job_ids)).values(enqueued_at=None))


def take_for_sending(s: Session, job_id: int, seen: datetime | None) -> bool:
    """Stamp a queued job whose enqueued_at is still `seen`; False if another sender won."""
    same = Job.enqueued_at.is_(None) if seen is None else Job.enqueued_at == seen
    return bool(
        s.execute(
            update(Job)
            .where(Job.id == job_id, Job.state == QUEUED, same)
            .values(enqueued_at=utcnow())
        ).rowcount
    )


def request_cancel(s: Session, job: Job) -> None:
    """A queued job is cancelled at once; a running one is stopped by its worker."""
    if job.state in TERMINAL_STATES:
        raise TransitionError(f"job {job.id} is already {job.state}")
    if job.state == QUEUED:
        done = s.execute(
            update(Job)
            .where(Job.id == job.id, Job.state == QUEUED)
            .values(state=CANCELLED, cancel_requested=True, finished_at=utcnow())
        ).rowcount
        if done:
            add_event(s, job.id, "cancelled", "cancelled before it started", job.attempts)
            return
    s.execute(update(Job).where(Job.id == job.id).values(cancel_requested=True))
    add_event(s, job.id, "cancel_requested", "", job.attempts)


def retry(s: Session, job: Job, extra_attempts: int) -> None:
    """Re-queue a failed or cancelled job; it resumes from its last checkpoint."""
    if job.state not in (FAILED, CANCELLED):
        raise TransitionError(f"only failed or cancelled jobs can be retried; job is {job.state}")
    s.execute(
        update(Job)
        .where(Job.id == job.id, Job.state == job.state)
        .values(
            state=QUEUED,
            cancel_requested=False,
            error=None,
            finished_at=None,
            enqueued_at=utcnow(),
            max_attempts=job.attempts + extra_attempts,
        )
    )
    add_event(s, job.id, "retried", "", job.attempts)


def claim(s: Session, job_id: int, worker_id: str) -> Job | None:
    """Take a queued job for this worker; None when it is not queued (a duplicate message)."""
    now = utcnow()
    won = s.execute(
        update(Job)
        .where(Job.id == job_id, Job.state == QUEUED, Job.cancel_requested.is_(False))
        .values(
            state=RUNNING,
            attempts=Job.attempts + 1,
            worker_id=worker_id,
            heartbeat_at=now,
            started_at=func.coalesce(Job.started_at, now),
            error=None,
        )
    ).rowcount
    if not won:
        return None
    job = s.get(Job, job_id, populate_existing=True)
    add_event(s, job_id, "started", f"on {worker_id}", job.attempts)
    return job


@dataclass
class Pulse:
    owned: bool  # False: the job was taken from us (reconciled); stop touching it
    cancel: bool
    worker_stopping: bool


def heartbeat(
    s: Session,
    job_id: int,
    worker_id: str,
    progress: dict[str, Any] | None = None,
    pid: int | None = None,
) -> Pulse:
    values: dict[str, Any] = {"heartbeat_at": utcnow()}
    if progress:
        values.update(
            progress_done=progress.get("done"),
            progress_total=progress.get("total"),
            progress_unit=str(progress.get("unit", ""))[:32],
        )
    if pid is not None:
        values["pid"] = pid
    owned = s.execute(
        update(Job)
        .where(Job.id == job_id, Job.state == RUNNING, Job.worker_id == worker_id)
        .values(**values)
    ).rowcount
    cancel = bool(s.scalar(select(Job.cancel_requested).where(Job.id == job_id)))
    stopping = s.scalar(select(Worker.state).where(Worker.id == worker_id)) == "stopping"
    return Pulse(owned=bool(owned), cancel=cancel, worker_stopping=stopping)


def finish(
    s: Session,
    job_id: int,
    worker_id: str,
    state: str,
    *,
    error: str | None = None,
    result: dict[str, Any] | None = None,
    message: str = "",
) -> bool:
    assert state in (SUCCEEDED, FAILED, CANCELLED)
    done = s.execute(
        update(Job)
        .where(Job.id == job_id, Job.state == RUNNING, Job.worker_id == worker_id)
        .values(state=state, error=error, result=result, finished_at=utcnow(), pid=None)
    ).rowcount
    if done:
        attempt = s.scalar(select(Job.attempts).where(Job.id == job_id)) or 0
        add_event(s, job_id, state, message or (error or ""), attempt)
    return bool(done)


def requeue_running(s: Session, job_id: int, worker_id: str | None, reason: str) -> bool:
    """Give a running job back to the queue (its run resumes from the last checkpoint)."""
    cond = [Job.id == job_id, Job.state == RUNNING]
    if worker_id is not None:
        cond.append(Job.worker_id == worker_id)
    done = s.execute(
        update(Job).where(*cond).values(state=QUEUED, worker_id=None, enqueued_at=utcnow())
    ).rowcount
    if done:
        attempt = s.scalar(select(Job.attempts).where(Job.id == job_id)) or 0
        add_event(s, job_id, "requeued", reason, attempt)
    return bool(done)


def reconcile_lost_runs(s: Session, stale_after_s: float, now: datetime | None = None) -> list[int]:
    """Running jobs whose heartbeat went stale: re-queue while attempts remain, else fail.

    Returns the ids re-queued (the caller publishes their messages)."""
    now = now or utcnow()
    cutoff = now - timedelta(seconds=stale_after_s)
    lost = s.scalars(select(Job).where(Job.state == RUNNING, Job.heartbeat_at < cutoff)).all()
    requeued = []
    for job in lost:
        silent = (now - job.heartbeat_at).total_seconds()
        reason = f"worker {job.worker_id} lost: no heartbeat for {silent:.0f} s"
        if lose_run(s, job, reason, Job.heartbeat_at == job.heartbeat_at, now):
            requeued.append(job.id)
    return requeued


def lose_run(s: Session, job: Job, reason: str, unchanged, now: datetime) -> bool:
    """A running job whose run is gone: re-queued while attempts remain (True), else failed;
    cancelled if a cancel was asked. `unchanged`: the condition that it is still as seen."""
    same = [Job.id == job.id, Job.state == RUNNING, unchanged]
    if job.cancel_requested:
        values = {"state": CANCELLED, "finished_at": now, "error": reason}
    elif job.attempts < job.max_attempts:
        values = {"state": QUEUED, "worker_id": None, "enqueued_at": now}
    else:
        values = {
            "state": FAILED,
            "finished_at": now,
            "error": f"{reason}; gave up after {job.attempts} attempts",
        }
    if not s.execute(update(Job).where(*same).values(**values)).rowcount:
        return False
    requeued = values["state"] == QUEUED
    add_event(s, job.id, "requeued" if requeued else values["state"], reason, job.attempts)
    return requeued


def waiting_jobs(
    s: Session, grace_s: float, now: datetime | None = None
) -> tuple[list[int], list[tuple[int, datetime]]]:
    """Queued jobs whose message was never sent, and those sent over grace_s ago, untaken."""
    cutoff = (now or utcnow()) - timedelta(seconds=grace_s)
    rows = s.execute(
        select(Job.id, Job.enqueued_at)
        .where(Job.state == QUEUED, Job.cancel_requested.is_(False))
        .order_by(Job.id)
    ).all()
    unsent = [i for i, at in rows if at is None]
    overdue = [(i, at) for i, at in rows if at is not None and at < cutoff]
    return unsent, overdue


def reclaim_dead_local_workers(s: Session, hostname: str) -> list[int]:
    """Workers of this host whose process is gone: offline, their running jobs re-queued."""
    rows = s.execute(
        select(Worker.id, Worker.pid).where(Worker.hostname == hostname, Worker.state != "offline")
    ).all()
    requeued = []
    for worker_id, pid in rows:
        if is_worker_process(pid):
            continue
        s.execute(update(Worker).where(Worker.id == worker_id).values(state="offline"))
        running = s.scalars(
            select(Job).where(Job.state == RUNNING, Job.worker_id == worker_id)
        ).all()
        for job in running:
            reason = f"worker {worker_id} is gone (process {pid} ended)"
            if lose_run(s, job, reason, Job.worker_id == worker_id, utcnow()):
                requeued.append(job.id)
    return requeued
