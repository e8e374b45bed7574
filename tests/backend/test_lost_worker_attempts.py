"""A job whose worker died is re-queued only while it has attempts
left, as a job whose heartbeat went stale is: max_attempts holds however the run was lost."""

import socket
import subprocess

from sqlalchemy import select

from backend import lifecycle
from backend.models import Job, JobEvent, Worker


def test_a_dead_workers_jobs_are_requeued_only_while_attempts_remain(db):
    gone = subprocess.Popen(["true"])
    gone.wait()  # a pid whose process has ended
    host = socket.gethostname()
    with db.session() as s:
        s.add(Worker(id="w-dead", hostname=host, pid=gone.pid, state="online"))
        spent = lifecycle.create_job(s, "synthetic", {}, max_attempts=1).id
        left = lifecycle.create_job(s, "synthetic", {}, max_attempts=2).id
        cancelled = lifecycle.create_job(s, "synthetic", {}, max_attempts=2).id
    for job_id in (spent, left, cancelled):
        with db.session() as s:
            assert lifecycle.claim(s, job_id, "w-dead") is not None
    with db.session() as s:
        lifecycle.request_cancel(s, s.get(Job, cancelled))
    with db.session() as s:
        requeued = lifecycle.reclaim_dead_local_workers(s, host)
    assert requeued == [left]
    with db.session() as s:
        jobs = {j.id: j for j in s.scalars(select(Job))}
        events = {
            job_id: [e.type for e in s.scalars(select(JobEvent).where(JobEvent.job_id == job_id))]
            for job_id in jobs
        }
    assert jobs[spent].state == "failed"
    assert f"process {gone.pid} ended" in jobs[spent].error
    assert "gave up after 1 attempts" in jobs[spent].error
    assert jobs[left].state == "queued" and events[left][-1] == "requeued"
    assert jobs[cancelled].state == "cancelled"
