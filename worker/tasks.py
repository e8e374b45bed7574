"""The Celery task and the worker's signal hooks (presence, reconciliation, shutdown)."""

import logging
import os
import signal

from celery import signals

from backend.celery_app import RUN_JOB, make_celery
from backend.db import Database
from backend.queue import JobQueue
from backend.settings import Settings
from worker.device import consumed_queues
from worker.reconcile import Presence
from worker.supervisor import Supervisor

log = logging.getLogger("mimiclab.worker")
settings = Settings()
app = make_celery(settings)
_state: dict[str, object] = {}


def _db() -> Database:
    """One engine per process (pool children are forked; engines must not cross a fork)."""
    if _state.get("pid") != os.getpid():
        _state.update(pid=os.getpid(), db=Database(settings.db_url), queue=JobQueue(settings))
    return _state["db"]  # type: ignore[return-value]


@app.task(name=RUN_JOB, bind=True)
def run_job(self, job_id: int) -> str | None:
    db = _db()
    supervisor = Supervisor(settings, db, _state["queue"], self.request.hostname)

    def interrupted(*_) -> None:
        # Celery terminates a late-acked task with SIGTERM when the broker connection is
        # lost (worker_cancel_long_running_tasks_on_connection_loss): stop the run with a
        # checkpoint and put the job back in the queue instead of dying mid-step.
        supervisor.interrupted = True

    previous = signal.signal(signal.SIGTERM, interrupted)
    try:
        state = supervisor.run(job_id)
    finally:
        signal.signal(signal.SIGTERM, previous)
    log.info("job %s: %s", job_id, state or "not queued; message dropped")
    return state


@signals.worker_ready.connect
def _on_ready(sender, **_) -> None:
    queues = consumed_queues(settings.worker_queues)
    presence = Presence(settings, _db(), _state["queue"], sender.hostname, queues)
    presence.set_state("online")
    presence.start()
    _state["presence"] = presence


@signals.worker_shutting_down.connect
def _on_shutting_down(**_) -> None:
    # running supervisors see `stopping`, checkpoint their runs and re-queue the jobs
    presence = _state.get("presence")
    if isinstance(presence, Presence):
        presence.set_state("stopping")


@signals.worker_shutdown.connect
def _on_shutdown(**_) -> None:
    presence = _state.get("presence")
    if isinstance(presence, Presence):
        presence.stop("offline")
