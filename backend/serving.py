"""The worker of `mimiclab serve`: started with the service, restarted with backoff when it
dies, stopped with it, and nothing it started may outlive it.

Before each start, orphans of this home (what an earlier `serve` or a dead worker left) are
ended, and the jobs of a dead worker are re-queued at once from their checkpoints. Readiness
is the truth: ok only while the worker process lives and its row says online with a fresh
heartbeat.
"""

import logging
import socket
import subprocess
import sys
import threading
import time
from datetime import timedelta

from sqlalchemy import select

from backend import lifecycle
from backend.db import Database
from backend.models import Worker, utcnow
from backend.ownership import reap_orphans
from backend.queue import JobQueue, queue_kinds
from backend.settings import Settings

log = logging.getLogger("mimiclab.serve")
HEALTHY_AFTER_S = 60.0  # a worker that lived this long starts the backoff over


class WorkerKeeper:
    def __init__(self, settings: Settings, db: Database, queue: JobQueue, preexec_fn=None):
        self.settings, self.db, self.queue, self.preexec_fn = settings, db, queue, preexec_fn
        self.proc: subprocess.Popen | None = None
        self.restarts = 0
        self.failures = 0  # consecutive short-lived workers: the backoff exponent
        self._started_at = 0.0
        self._stopping = threading.Event()
        self._watcher = threading.Thread(target=self._watch, name="worker-keeper", daemon=True)

    @property
    def grace_s(self) -> float:
        return self.settings.cancel_grace_s + 15

    def start(self) -> None:
        self._spawn()
        self._watcher.start()

    def _spawn(self) -> None:
        ended = reap_orphans(self.settings.home, self.grace_s)
        if ended:
            log.warning("ended orphaned processes of %s: %s", self.settings.home, ended)
        self._reclaim()
        self.proc = subprocess.Popen([sys.executable, "-m", "worker"], preexec_fn=self.preexec_fn)
        self._started_at = time.monotonic()
        log.info("worker started (pid %d)", self.proc.pid)

    def _reclaim(self) -> None:
        """Re-queue the jobs of this host's dead workers now, not after a stale heartbeat."""
        with self.db.session() as s:
            requeued = lifecycle.reclaim_dead_local_workers(s, socket.gethostname())
            kinds = queue_kinds(s, requeued)
        for job_id in requeued:
            try:
                self.queue.publish(job_id, kinds[job_id])
            except Exception as e:  # the new worker's reconciliation sends it
                log.warning("could not publish job %s: %s", job_id, e)
                with self.db.session() as s:
                    lifecycle.mark_unsent(s, [job_id])

    def _watch(self) -> None:
        while not self._stopping.wait(0.5):
            rc = self.proc.poll()
            if rc is None:
                if time.monotonic() - self._started_at > HEALTHY_AFTER_S:
                    self.failures = 0
                continue
            delay = min(2.0**self.failures, self.settings.worker_restart_backoff_max_s)
            pid = self.proc.pid
            log.error("worker (pid %d) exited with %s; restarting in %.0f s", pid, rc, delay)
            self.failures += 1
            try:
                self._reclaim()  # its row offline and its jobs re-queued while we wait
            except Exception:
                log.exception("could not re-queue the dead worker's jobs")
            if self._stopping.wait(delay):
                return
            try:
                self._spawn()
                self.restarts += 1
            except Exception:
                log.exception("could not restart the worker")

    def stop(self) -> None:
        """Warm shutdown (the worker checkpoints and re-queues its running job), then end
        whatever it left: nothing outlives `serve`."""
        self._stopping.set()
        if self._watcher.is_alive():
            self._watcher.join(5)
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(self.grace_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        reap_orphans(self.settings.home, 2.0)  # runs that ignored SIGTERM, and the like

    def status(self) -> str:
        """ "ok", or why the worker cannot take jobs now (for /api/ready)."""
        proc = self.proc
        if proc is None or proc.poll() is not None:
            return "down: the worker process is not running (restarting)"
        fresh = utcnow() - timedelta(seconds=self.settings.heartbeat_stale_s)
        with self.db.read_session() as s:
            row = s.execute(
                select(Worker.state, Worker.heartbeat_at).where(
                    Worker.pid == proc.pid, Worker.hostname == socket.gethostname()
                )
            ).first()
        if row is None:
            return "starting: the worker has not reported yet"
        if row.state != "online" or row.heartbeat_at < fresh:
            return f"down: the worker is {row.state}, last heartbeat {row.heartbeat_at:%H:%M:%S}"
        return "ok"
