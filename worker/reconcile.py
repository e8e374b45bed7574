"""Reconciliation: the jobs table is the truth, the broker only a wake-up call.

Reconciler.run, on worker start and every `reconcile_interval_s`, by every worker (the
transitions are conditional UPDATEs, so workers racing here are harmless):
- a worker of this host whose process is gone (killed, or its `serve` restarted) is marked
  offline and its running jobs are re-queued at once, without waiting for the stale heartbeat;
- a running job whose heartbeat is stale is re-queued from its last checkpoint, or failed
  with the reason once it has used `max_attempts`;
- a queued job whose message was never sent (broker down at submit) is published;
- queued jobs sent long ago are re-published when the broker holds fewer messages than
  there are such jobs (a broker restarted without persistence lost them). A duplicate is
  harmless: a worker drops a message whose job is not queued.
"""

import logging
import os
import socket
import threading
import time
from datetime import timedelta

from sqlalchemy import update
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert

from backend import lifecycle
from backend.db import Database
from backend.models import Worker, utcnow
from backend.queue import JobQueue, queue_kinds
from backend.settings import Settings
from worker.device import describe

log = logging.getLogger("mimiclab.worker")


class Reconciler:
    def __init__(self, settings: Settings, db: Database, queue: JobQueue):
        self.settings, self.db, self.queue = settings, db, queue
        # overdue jobs seen missing from the broker last round: a message a worker has just
        # received but not yet claimed is missing too, for a moment, so act on the second look
        self.suspects: set[tuple[int, object]] = set()

    def run(self) -> list[int]:
        """One round; returns the ids of the jobs published."""
        settings, db, queue = self.settings, self.db, self.queue
        with db.session() as s:
            requeued = lifecycle.reclaim_dead_local_workers(s, socket.gethostname())
            requeued += lifecycle.reconcile_lost_runs(s, settings.heartbeat_stale_s)
            cutoff = utcnow() - timedelta(seconds=settings.heartbeat_stale_s)
            s.execute(
                update(Worker)
                .where(Worker.state != "offline", Worker.heartbeat_at < cutoff)
                .values(state="offline")
            )
        with db.session() as s:
            unsent, overdue = lifecycle.waiting_jobs(s, settings.requeue_grace_s)
            claims: list[tuple[int, object]] = [(i, None) for i in unsent]
            missing: set[tuple[int, object]] = set()
            if overdue:
                try:
                    if queue.depth() < len(overdue):
                        missing = set(overdue)
                except Exception as e:
                    log.warning("broker unreachable while reconciling: %s", e)
            claims += sorted(missing & self.suspects, key=lambda c: c[0])
            self.suspects = missing - self.suspects
            send = requeued + [i for i, seen in claims if lifecycle.take_for_sending(s, i, seen)]
        published = []
        with db.read_session() as s:
            kinds = queue_kinds(s, send)
        for n, job_id in enumerate(send):
            try:
                queue.publish(job_id, kinds[job_id])
            except Exception as e:
                log.warning("broker unreachable while reconciling: %s", e)
                with db.session() as s:
                    lifecycle.mark_unsent(s, send[n:])
                break
            published.append(job_id)
        if published:
            log.info("published jobs %s", published)
        return published


class Presence(threading.Thread):
    """The worker's row (heartbeat, state) and the periodic reconciliation."""

    def __init__(
        self,
        settings: Settings,
        db: Database,
        queue: JobQueue,
        worker_id: str,
        queues: list[str] | None = None,
    ):
        super().__init__(name="mimiclab-presence", daemon=True)
        self.settings, self.db, self.queue, self.worker_id = settings, db, queue, worker_id
        self.queues = queues or ["cpu"]
        self.device, self.memory_bytes = describe(self.queues)
        self.reconciler = Reconciler(settings, db, queue)
        self.stopped = threading.Event()

    def set_state(self, state: str) -> None:
        now = utcnow()
        row = {
            "id": self.worker_id,
            "hostname": socket.gethostname(),
            "pid": os.getpid(),
            "state": state,
            "concurrency": self.settings.worker_concurrency,
            "started_at": now,
            "heartbeat_at": now,
            "queues": ",".join(self.queues),
            "device": self.device,
            "memory_bytes": self.memory_bytes,
        }
        insert = sqlite_insert if self.db.is_sqlite else pg_insert
        stmt = insert(Worker).values(**row)
        stmt = stmt.on_conflict_do_update(
            index_elements=["id"], set_={"state": state, "heartbeat_at": now}
        )
        with self.db.session() as s:
            s.execute(stmt)

    def beat(self) -> None:
        """Heartbeat without touching the state (it may be `stopping` already)."""
        with self.db.session() as s:
            found = s.execute(
                update(Worker).where(Worker.id == self.worker_id).values(heartbeat_at=utcnow())
            ).rowcount
        if not found:
            self.set_state("online")

    def run(self) -> None:
        beat = min(5.0, self.settings.heartbeat_stale_s / 3, self.settings.reconcile_interval_s)
        next_reconcile = time.monotonic()
        while not self.stopped.is_set():
            try:
                self.beat()
                if time.monotonic() >= next_reconcile:
                    self.reconciler.run()
                    next_reconcile = time.monotonic() + self.settings.reconcile_interval_s
            except Exception:  # the database may be restarting; try again next beat
                log.exception("worker heartbeat or reconciliation failed")
            self.stopped.wait(beat)

    def stop(self, state: str) -> None:
        self.stopped.set()
        try:
            self.set_state(state)
        except Exception:
            log.exception("could not mark worker %s %s", self.worker_id, state)
