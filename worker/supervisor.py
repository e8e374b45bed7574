"""Run one claimed job: `mimic job run RUN_DIR` in its own process group, supervised.

The loop heartbeats the job row, ingests what the run writes, and obeys the database: a
cancel flag or a stopping worker gets SIGTERM (the run checkpoints and exits 3) and, after
the grace period, SIGKILL of the whole group. A job taken from us by reconciliation is
killed at once. The child dies with this process (PR_SET_PDEATHSIG), so a worker killed
with -9 leaves no run behind writing into a directory that a new attempt resumes from. The
job's quotas (worker.quotas: run-directory bytes, checkpoint rate, metric rows, the memory of
all its processes) are checked at every poll, and a job over one fails naming it. Each poll
ingests for at most INGEST_BUDGET_S, so a run that floods its directory cannot keep the loop
from its heartbeat or from a cancel. A stopping worker claims nothing (the job stays
queued for the next worker), and a run interrupted by a stopping worker is re-queued however
it ended. The database may go away for a while (a restart): the run goes on, and the
supervisor catches up when it is back.
"""

import logging
import os
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError

from backend import lifecycle, references
from backend.db import Database
from backend.metricstore import forget_metrics_after
from backend.models import CANCELLED, FAILED, SUCCEEDED, Checkpoint, Job, Worker
from backend.queue import JobQueue, queue_kinds
from backend.retention import Retention
from backend.settings import Settings, unwritable
from mimic.atomic import write_atomic
from mimic.runs.context import EXIT_BAD_CONFIG, EXIT_OK, EXIT_STOPPED, EXIT_UNWRITABLE
from mimic.runs.rundir import ForeignRunDir, RunDir, checkpoint_step
from worker.evalclips import ClipCadence, EvalClips
from worker.ingest import RunIngest, log_tail, read_progress, read_result
from worker.processes import is_run_of, kill_group, mimic_command, run_preexec
from worker.quotas import RunQuotas

log = logging.getLogger("mimiclab.worker")
DB_OUTAGE_S = 600.0  # how long the end of a run waits for a database that went away
INGEST_BUDGET_S = 1.0  # ingest per poll, at most (then heartbeat, cancel, quotas)


def unavailable(e: DBAPIError) -> bool:
    """Is this the database being away (worth retrying), not it refusing what was sent?"""
    return isinstance(e, OperationalError | InterfaceError) or e.connection_invalidated


def retry_db(what: str, fn, *args, deadline_s: float = DB_OUTAGE_S):
    """fn(*args), retried while the database is unreachable, up to deadline_s; any other
    database error (a value it refuses) is raised at once."""
    deadline, pause = time.monotonic() + deadline_s, 0.2
    while True:
        try:
            return fn(*args)
        except DBAPIError as e:
            if not unavailable(e) or time.monotonic() > deadline:
                raise
            log.warning("%s: database unavailable (%s); retrying", what, type(e.orig).__name__)
            time.sleep(pause)
            pause = min(pause * 2, 5.0)


@dataclass
class Stop:
    """Why the supervisor is stopping the run; None fields: not stopping."""

    reason: str | None = None  # "cancel", "interrupted" or "quota"
    term_at: float | None = None
    killed: bool = False
    detail: str = ""  # which quota, by how much


class Supervisor:
    def __init__(self, settings: Settings, db: Database, queue: JobQueue, worker_id: str):
        self.settings, self.db, self.queue, self.worker_id = settings, db, queue, worker_id
        self.interrupted = False  # set by the SIGTERM handler of the task (broker lost)

    def run(self, job_id: int) -> str | None:
        """The job's end state, or None when the message was a duplicate (or this worker
        is stopping: the job stays queued, marked unsent, for the next worker to take)."""
        with self.db.session() as s:
            if self.interrupted or self._stopping(s):
                lifecycle.mark_unsent(s, [job_id])
                log.info("job %s: not taken, this worker is stopping", job_id)
                return None
            job = lifecycle.claim(s, job_id, self.worker_id)
            if job is None:
                return None
            prev_pid, kind, config = job.pid, job.kind, dict(job.config)
            attempt, uid = job.attempts, job.uid
            run_dir = self.settings.run_dir(job)
        if prev_pid and is_run_of(prev_pid, run_dir):
            kill_group(prev_pid, signal.SIGKILL)  # an earlier attempt on this host lingers
        try:
            if uid is not None:  # (a job from before migration 0005 has no identity to check)
                RunDir(run_dir).claim(uid)
            resume_step = self._prepare(job_id, run_dir, kind, config)
        except ForeignRunDir as e:
            with self.db.session() as s:
                lifecycle.finish(s, job_id, self.worker_id, FAILED, error=f"not resumed: {e}")
            return FAILED
        except OSError as e:  # the home refused a write: not this job's fault
            return self._unwritable(job_id, run_dir, f"{type(e).__name__}: {e}")
        if resume_step is not None:
            with self.db.session() as s:
                lifecycle.add_event(
                    s, job_id, "resumed", f"from checkpoint step {resume_step}", attempt
                )
        try:
            return self._supervise(job_id, run_dir, kind)
        except DBAPIError as e:
            if unavailable(e):
                raise
            return self._refused(job_id, e)

    def _stopping(self, s) -> bool:
        return s.scalar(select(Worker.state).where(Worker.id == self.worker_id)) == "stopping"

    def _prepare(self, job_id: int, path: Path, kind: str, config: dict) -> int | None:
        """Write the job file and the artifacts it names, restore the newest checkpoint from
        the database when this host lacks it, and cut the metrics past it (here and in the
        database; all of them when there is none). Returns the checkpoint's step."""
        rd = RunDir(path)
        rd.write_job(kind, config)
        with self.db.session() as s:
            references.materialize(s, config)
        local = rd.latest_checkpoint()
        step = checkpoint_step(local.name) if local else None
        with self.db.session() as s:
            newest = s.scalar(
                select(Checkpoint)
                .where(Checkpoint.job_id == job_id)
                .order_by(Checkpoint.step.desc())
                .limit(1)
            )
            if newest is not None and (step is None or newest.step > step):
                target = rd.checkpoints / newest.filename
                write_atomic(target, newest.data)
                rd.mark_latest(target)
                step = newest.step
            cut = -1 if step is None else step  # steps are >= 0
            forget_metrics_after(s, job_id, cut)
        rd.truncate_metrics_after(cut)
        return step

    def _supervise(self, job_id: int, run_dir: Path, kind: str) -> str | None:
        ingest = RunIngest(
            self.db,
            job_id,
            run_dir,
            Retention.from_settings(self.settings),
            self.settings.checkpoint_best_metric,
            self.settings.job_max_metric_rows,
        )
        quotas = RunQuotas.from_settings(self.settings, run_dir)
        clips = None
        if kind == "train" and self.settings.eval_clips:
            clips = EvalClips(
                run_dir,
                mimic_command(),
                self.settings.eval_clip_seconds,
                self.settings.eval_clip_timeout_s,
                ClipCadence(
                    self.settings.eval_clip_min_interval_s,
                    self.settings.eval_clip_every,
                    self.settings.eval_clip_max,
                ),
                stored=ingest.clip_names,
                memory_limit_mb=self.settings.run_memory_limit_mb,
            )
        log_path = RunDir(run_dir).log_file
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        try:
            log_file = log_path.open("ab")
        except OSError as e:
            return self._unwritable(job_id, run_dir, f"{type(e).__name__}: {e}")
        with log_file:
            proc = subprocess.Popen(
                [*mimic_command(), "job", "run", str(run_dir)],
                stdin=subprocess.DEVNULL,
                stdout=log_file,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # its own process group: signals reach all of it
                preexec_fn=run_preexec(self.settings.run_memory_limit_mb),
                env=env,
                # without server paths, a bare relative name must not find the worker's files
                cwd=None if self.settings.server_paths_allowed else run_dir,
            )
        stop = Stop()
        try:
            while True:
                rc = proc.poll()
                try:
                    pulse = self._pulse(job_id, run_dir, proc.pid)
                    # (a job taken from us gets none of this run's rows; a run that ended or is
                    # stopping gets the rest after its exit, so its exit is seen at once)
                    if pulse.owned and rc is None and stop.reason is None:
                        ingest.poll(budget_s=INGEST_BUDGET_S)
                except DBAPIError as e:  # the run goes on; catch up once the database is back
                    if not unavailable(e):
                        raise
                    log.warning("job %s: database unavailable (%s)", job_id, type(e.orig).__name__)
                    time.sleep(self.settings.poll_interval_s)
                    continue
                if not pulse.owned:
                    log.warning("job %s was taken from this worker; killing its run", job_id)
                    kill_group(proc.pid, signal.SIGKILL)
                    proc.wait()
                    return None
                groups = {proc.pid} | ({clips.proc.pid} if clips and clips.proc else set())
                if why := quotas.exceeded(ingest, groups):
                    self._over_quota(job_id, why, stop)
                    kill_group(proc.pid, signal.SIGKILL)
                    rc = proc.wait()
                    break
                if rc is None:
                    self._obey(proc, pulse, stop)
                    if clips is not None and stop.reason is None:
                        clips.poll()
                elif not (
                    rc == EXIT_OK
                    and clips is not None
                    and not pulse.cancel
                    and clips.poll(final=True)
                ):
                    break  # (a finished training run first gets its final checkpoint's clip)
                time.sleep(self.settings.poll_interval_s)
        finally:
            kill_group(proc.pid, signal.SIGKILL)  # whatever the run left in its group
            proc.wait()
            if clips is not None:
                clips.kill()
        # the rest in bounded polls, heartbeating between them: a long backlog is no lost worker;
        # of a stopped run's backlog of checkpoints only the newest that retention keeps
        newest = self.settings.checkpoint_keep_last if stop.reason else None
        while not retry_db(
            f"job {job_id}: final ingest", ingest.poll, True, INGEST_BUDGET_S, newest
        ):
            if not retry_db(f"job {job_id}: heartbeat", self._pulse, job_id, run_dir, None).owned:
                return None
        if stop.reason != "quota" and (why := quotas.exceeded(ingest, set())):
            self._over_quota(job_id, why, stop)  # (found in the last of what the run wrote)
        return retry_db(f"job {job_id}: conclusion", self._conclude, job_id, run_dir, rc, stop)

    def _over_quota(self, job_id: int, why: str, stop: Stop) -> None:
        log.warning("job %s: %s", job_id, why)
        stop.reason, stop.detail, stop.killed = "quota", why, True

    def _refused(self, job_id: int, e: DBAPIError) -> str:
        """A database error that retrying cannot cure (it refused a value of the run): the
        job fails with it, and the worker goes on to the next."""
        why = str(e.orig).strip().splitlines()[0][:300] if e.orig is not None else str(e)[:300]
        log.error("job %s: the database refused the run's output: %s", job_id, why)
        with self.db.session() as s:
            lifecycle.finish(
                s,
                job_id,
                self.worker_id,
                FAILED,
                error=f"the database refused the run's output ({type(e.orig).__name__}): {why}",
            )
        return FAILED

    def _pulse(self, job_id: int, run_dir: Path, pid: int | None) -> lifecycle.Pulse:
        with self.db.session() as s:
            return lifecycle.heartbeat(s, job_id, self.worker_id, read_progress(run_dir), pid)

    def _obey(self, proc: subprocess.Popen, pulse: lifecycle.Pulse, stop: Stop) -> None:
        if stop.reason is None:
            if pulse.cancel:
                stop.reason = "cancel"
            elif pulse.worker_stopping or self.interrupted:
                stop.reason = "interrupted"
            if stop.reason:
                kill_group(proc.pid, signal.SIGTERM)
                stop.term_at = time.monotonic()
        elif not stop.killed and time.monotonic() - stop.term_at > self.settings.cancel_grace_s:
            kill_group(proc.pid, signal.SIGKILL)
            stop.killed = True

    def _conclude(self, job_id: int, run_dir: Path, rc: int, stop: Stop) -> str | None:
        with self.db.session() as s:
            job = s.get(Job, job_id)
            step = job.checkpoint_step
        at = f" at checkpoint step {step}" if step else ""
        if stop.reason == "quota":
            state, error, msg = FAILED, stop.detail, ""
        elif rc == EXIT_OK:
            state, error, msg = SUCCEEDED, None, ""
        elif stop.reason == "cancel":
            how = "killed after the grace period" if stop.killed else f"stopped{at}"
            state, error, msg = CANCELLED, None, how
        elif (
            stop.reason == "interrupted" and (rc in (EXIT_STOPPED, -signal.SIGTERM) or stop.killed)
        ) or (stop.reason is None and rc == EXIT_STOPPED):
            # -SIGTERM: stopped before its own handler was in place; EXIT_STOPPED without a
            # reason: stopped from outside (the reaper of a restarted `serve`), not a failure
            with self.db.session() as s:
                lifecycle.requeue_running(
                    s, job_id, self.worker_id, f"interrupted (worker stopping or broker lost){at}"
                )
            self._publish(job_id)
            return "queued"
        elif rc == EXIT_UNWRITABLE:
            return self._unwritable(job_id, run_dir, log_tail(RunDir(run_dir).log_file, 1))
        elif rc == EXIT_BAD_CONFIG:
            tail = log_tail(RunDir(run_dir).log_file, 5)
            state, error, msg = FAILED, f"configuration rejected: {tail}", ""
        else:
            why = f"killed by signal {-rc}" if rc < 0 else f"exit status {rc}"
            state, error, msg = FAILED, f"{why}\n{log_tail(RunDir(run_dir).log_file)}", ""
        with self.db.session() as s:
            lifecycle.finish(
                s,
                job_id,
                self.worker_id,
                state,
                error=error,
                result=read_result(run_dir) if state == SUCCEEDED else None,
                message=msg,
            )
        return state

    def _unwritable(self, job_id: int, run_dir: Path, why: str) -> str | None:
        """The home refused a write of the run (made read-only a while, full): wait, with a
        heartbeat, until it takes a file again (home_retry_wait_s at most), then give the job
        to its next attempt, or fail it with the reason when none is left."""
        log.warning("job %s: the home could not be written (%s); retrying", job_id, why)
        deadline = time.monotonic() + self.settings.home_retry_wait_s
        while unwritable(run_dir if run_dir.is_dir() else run_dir.parent):
            pulse = self._pulse(job_id, run_dir, None)
            if not pulse.owned:
                return None
            if pulse.cancel or time.monotonic() > deadline:
                break
            time.sleep(self.settings.poll_interval_s)
        reason = f"the home could not be written: {why}"
        with self.db.session() as s:
            job = s.get(Job, job_id)
            if job.cancel_requested:
                lifecycle.finish(s, job_id, self.worker_id, CANCELLED, message=reason)
                return CANCELLED
            if job.attempts >= job.max_attempts:
                error = f"{reason} (gave up after {job.attempts} attempts)"
                lifecycle.finish(s, job_id, self.worker_id, FAILED, error=error)
                return FAILED
            lifecycle.requeue_running(s, job_id, self.worker_id, reason)
        self._publish(job_id)
        return "queued"

    def _publish(self, job_id: int) -> None:
        try:
            with self.db.read_session() as s:
                kind = queue_kinds(s, [job_id])[job_id]
            self.queue.publish(job_id, kind)
        except Exception as e:  # broker down: reconciliation sends it later
            log.warning("could not publish job %s: %s", job_id, e)
            with self.db.session() as s:
                lifecycle.mark_unsent(s, [job_id])
