"""The job state machine: exclusive claims, ownership, and reconciliation of lost runs."""

from datetime import timedelta

from sqlalchemy import update

from backend import lifecycle
from backend.models import Job, utcnow


def queued_job(db, max_attempts=2) -> int:
    with db.session() as s:
        return lifecycle.create_job(s, "synthetic", {}, max_attempts=max_attempts).id


def state(db, job_id) -> Job:
    with db.session() as s:
        return s.get(Job, job_id)


def test_only_one_claim_wins_and_only_the_owner_beats(db):
    job_id = queued_job(db)
    with db.session() as s:
        assert lifecycle.claim(s, job_id, "w1") is not None
    with db.session() as s:
        assert lifecycle.claim(s, job_id, "w2") is None  # a duplicate message
    with db.session() as s:
        assert lifecycle.heartbeat(s, job_id, "w1", {"done": 3, "total": 9, "unit": "x"}).owned
        assert not lifecycle.heartbeat(s, job_id, "w2").owned
    job = state(db, job_id)
    assert (job.state, job.attempts, job.worker_id, job.progress_done) == ("running", 1, "w1", 3)


def test_cancel_flag_reaches_the_heartbeat(db):
    job_id = queued_job(db)
    with db.session() as s:
        lifecycle.claim(s, job_id, "w1")
    with db.session() as s:
        lifecycle.request_cancel(s, s.get(Job, job_id))
    with db.session() as s:
        assert lifecycle.heartbeat(s, job_id, "w1").cancel
        assert lifecycle.finish(s, job_id, "w1", "cancelled")
    assert state(db, job_id).state == "cancelled"


def test_stale_runs_are_requeued_until_attempts_run_out(db):
    job_id = queued_job(db, max_attempts=2)
    for attempt in (1, 2):
        with db.session() as s:
            assert lifecycle.claim(s, job_id, f"w{attempt}") is not None
        with db.session() as s:  # alive: nothing happens
            assert lifecycle.reconcile_lost_runs(s, stale_after_s=60) == []
        with db.session() as s:
            old = utcnow() - timedelta(seconds=120)
            s.execute(update(Job).where(Job.id == job_id).values(heartbeat_at=old))
        with db.session() as s:
            requeued = lifecycle.reconcile_lost_runs(s, stale_after_s=60)
        if attempt == 1:
            assert requeued == [job_id] and state(db, job_id).state == "queued"
            with db.session() as s:  # stamped as sent: no second sender within the grace
                assert lifecycle.waiting_jobs(s, grace_s=30) == ([], [])
                unsent, overdue = lifecycle.waiting_jobs(s, grace_s=0)
                assert unsent == [] and [i for i, _ in overdue] == [job_id]
        else:
            job = state(db, job_id)
            assert requeued == [] and job.state == "failed"
            assert "w2 lost" in job.error and "after 2 attempts" in job.error
    with db.session() as s:  # the first worker, back from the dead, owns nothing
        assert not lifecycle.heartbeat(s, job_id, "w1").owned
        assert not lifecycle.finish(s, job_id, "w1", "succeeded")
