"""The sweep driver: creates a sweep's trials as ordinary jobs up to its concurrency, reads
their evaluation metric for the pruner, cancels the pruned ones (their runs checkpoint on
the way out) and records each trial's objective when its job ends.

All of a sweep's state is in its rows (sweeps, sweep_trials, and the trials' jobs and
metrics); the planner (mimic.sweeps.planner) decides from those alone, so a driver started
after a crash goes on where the last one stood. A trial's row and its job are inserted in one
transaction and (sweep_id, number) is unique: two drivers racing (two API processes) create
each trial once; every other change is an UPDATE conditional on the trial still running.

`mimiclab serve` runs one driver thread (SweepDriver); POST /api/sweeps advances a new
sweep once itself, so that its first trials are queued when the response is sent.
"""

import logging
import threading
from typing import Any

from pydantic import ValidationError
from sqlalchemy import func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from backend import lifecycle
from backend.db import Database
from backend.models import (
    FAILED,
    SUCCEEDED,
    TERMINAL_STATES,
    Job,
    Metric,
    Sweep,
    SweepTrial,
    utcnow,
)
from backend.queue import JobQueue, queue_kind
from backend.settings import Settings
from mimic.jobs import job_kinds
from mimic.sweeps.planner import Planner, TrialRecord, prune_decisions
from mimic.sweeps.spec import SweepSpec

log = logging.getLogger("mimiclab.sweeps")
RUNNING_SWEEP, FINISHED_SWEEP, CANCELLED_SWEEP = "running", "finished", "cancelled"


def record_of(t: SweepTrial) -> TrialRecord:
    return TrialRecord(
        number=t.number,
        params=dict(t.params),
        seed=t.seed,
        state=t.state,
        value=t.value,
        intermediate={int(k): float(v) for k, v in (t.intermediate or {}).items()},
        pruner_attrs=dict(t.pruner_attrs or {}),
    )


def trials_of(s: Session, sweep_id: int) -> list[SweepTrial]:
    return list(
        s.scalars(
            select(SweepTrial).where(SweepTrial.sweep_id == sweep_id).order_by(SweepTrial.number)
        )
    )


def objective_of(s: Session, spec: SweepSpec, job_id: int) -> float | None:
    """The objective of a finished job from its stored metric rows."""
    rows = Metric.job_id == job_id, Metric.name == spec.objective.metric
    if spec.objective.mode == "last":
        return s.scalar(select(Metric.value).where(*rows).order_by(Metric.step.desc()).limit(1))
    best = func.min if spec.objective.direction == "min" else func.max
    return s.scalar(select(best(Metric.value)).where(*rows))


def new_intermediate(s: Session, metric: str, job_id: int, after: int) -> dict[int, float]:
    rows = s.execute(
        select(Metric.step, Metric.value)
        .where(Metric.job_id == job_id, Metric.name == metric, Metric.step > after)
        .order_by(Metric.step)
    )
    return {int(step): float(value) for step, value in rows}


def _finish_trial(s: Session, trial: SweepTrial, values: dict[str, Any]) -> None:
    s.execute(
        update(SweepTrial)
        .where(SweepTrial.id == trial.id, SweepTrial.state == "running")
        .values(finished_at=utcnow(), **values)
    )


def advance(db: Database, settings: Settings, sweep_id: int) -> list[tuple[int, str]]:
    """One step of one sweep: finished jobs recorded, pruning decided, free places filled.
    Returns the (job id, queue) of the jobs it created, to publish."""
    with db.session() as s:
        sweep = s.get(Sweep, sweep_id)
        if sweep is None or sweep.state != RUNNING_SWEEP:
            return []
        spec = SweepSpec.model_validate(sweep.spec)
        trials = trials_of(s, sweep_id)
        running = [t for t in trials if t.state == "running" and t.job_id is not None]
        jobs = {
            j.id: j for j in s.scalars(select(Job).where(Job.id.in_([t.job_id for t in running])))
        }
        records = {t.number: record_of(t) for t in trials}
        fresh = []
        for t in running:
            job = jobs.get(t.job_id)
            if job is None:
                _finish_trial(s, t, {"state": "failed", "error": "its job was deleted"})
                records[t.number].state = "failed"
                continue
            after = max(records[t.number].intermediate, default=0)
            more = new_intermediate(s, spec.intermediate_metric, job.id, after)
            if more:
                records[t.number].intermediate.update(more)
                fresh.append(t)
            if job.state in TERMINAL_STATES:
                _record_end(s, spec, t, job, records[t.number])
        _prune(s, spec, records, [t for t in fresh if records[t.number].state == "running"])
        for t in fresh:
            s.execute(
                update(SweepTrial)
                .where(SweepTrial.id == t.id)
                .values(intermediate={str(k): v for k, v in records[t.number].intermediate.items()})
            )
    created = _fill(db, settings, sweep_id)
    _close_if_done(db, sweep_id)
    return created


def _record_end(s: Session, spec: SweepSpec, t: SweepTrial, job: Job, rec: TrialRecord) -> None:
    if job.state == SUCCEEDED:
        value = objective_of(s, spec, job.id)
        if value is None:
            error = f"the job logged no {spec.objective.metric!r}"
            _finish_trial(s, t, {"state": "failed", "error": error})
            rec.state = "failed"
        else:
            _finish_trial(s, t, {"state": "complete", "value": value})
            rec.state, rec.value = "complete", value
    else:
        error = job.error if job.state == FAILED else "its job was cancelled"
        _finish_trial(s, t, {"state": "failed", "error": error})
        rec.state = "failed"


def _prune(s: Session, spec: SweepSpec, records: dict[int, TrialRecord], fresh: list) -> None:
    decisions = prune_decisions(spec, list(records.values()), [t.number for t in fresh])
    for t in fresh:
        if t.number not in decisions:
            continue
        prune, attrs = decisions[t.number]
        values: dict[str, Any] = {"pruner_attrs": attrs}
        if prune:
            step = max(records[t.number].intermediate)
            values.update(state="pruned", pruned_step=step, finished_at=utcnow())
        done = s.execute(
            update(SweepTrial)
            .where(SweepTrial.id == t.id, SweepTrial.state == "running")
            .values(**values)
        ).rowcount
        if prune and done:
            job = s.get(Job, t.job_id)
            if job is not None and job.state not in TERMINAL_STATES:
                lifecycle.request_cancel(s, job)  # a running job stops at a checkpoint
                lifecycle.add_event(s, job.id, "pruned", f"sweep pruned it at step {step}")


def _fill(db: Database, settings: Settings, sweep_id: int) -> list[tuple[int, str]]:
    """Create trials while fewer than `concurrency` run; one transaction per trial, so a
    trial made by a racing driver costs this one only a re-read."""
    created: list[tuple[int, str]] = []
    planner: Planner | None = None
    lost = running = 0
    while True:
        try:
            with db.session() as s:
                sweep = s.get(Sweep, sweep_id)
                if sweep is None or sweep.state != RUNNING_SWEEP:
                    return created
                spec = SweepSpec.model_validate(sweep.spec)
                if planner is None:
                    trials = trials_of(s, sweep_id)
                    planner = Planner(spec, [record_of(t) for t in trials])
                    running = _busy(s, sweep_id)
                if running >= spec.budget.concurrency:
                    return created
                made = _create_next(s, settings, sweep, spec, planner)
        except IntegrityError:  # another driver made that trial number: read again
            lost, planner = lost + 1, None
            if lost > 3:
                raise
            continue
        if made is None:
            return created
        if made:
            created.append(made)
            running += 1


def _busy(s: Session, sweep_id: int) -> int:
    """Trials that hold a place: running ones, and decided ones whose job has not ended (a
    pruned run writing its checkpoint)."""
    return s.scalar(
        select(func.count(SweepTrial.id))
        .outerjoin(Job, SweepTrial.job_id == Job.id)
        .where(
            SweepTrial.sweep_id == sweep_id,
            or_(SweepTrial.state == "running", Job.state.not_in(TERMINAL_STATES)),
        )
    )


def _create_next(
    s: Session, settings: Settings, sweep: Sweep, spec: SweepSpec, planner: Planner
) -> tuple[int, str] | bool | None:
    """The next trial and its job: (job id, queue); False: the point failed the kind's
    schema (the trial is recorded failed, no job); None: the budget is spent."""
    record = planner.next()
    if record is None:
        return None
    trial = SweepTrial(
        sweep_id=sweep.id,
        number=record.number,
        params=record.params,
        seed=record.seed,
        state="running",
        intermediate={},
        pruner_attrs={},
    )
    raw = spec.trial_config(sweep.base_config, record.params, record.seed)
    try:
        config = job_kinds()[sweep.kind].config_model.model_validate(raw).model_dump(mode="json")
    except ValidationError as e:  # the space was checked at submit; an interior point failed
        record.state = "failed"
        trial.state, trial.error, trial.finished_at = "failed", str(e), utcnow()
        s.add(trial)
        s.flush()
        return False
    name = f"{sweep.name or f'sweep {sweep.id}'} #{record.number}"
    job = lifecycle.create_job(
        s,
        sweep.kind,
        config,
        max_attempts=settings.max_attempts,
        name=name[:200],
        experiment_id=sweep.experiment_id,
    )
    trial.job_id = job.id
    s.add(trial)
    s.flush()  # the unique (sweep, number) is checked here, before the commit
    return job.id, queue_kind(config)


def _close_if_done(db: Database, sweep_id: int) -> None:
    """Finished: every trial made and decided, and every trial's job ended (a pruned one's
    run may still be writing its checkpoint)."""
    with db.session() as s:
        sweep = s.get(Sweep, sweep_id)
        if sweep is None or sweep.state != RUNNING_SWEEP:
            return
        count, running = s.execute(
            select(
                func.count(SweepTrial.id),
                func.count(SweepTrial.id).filter(SweepTrial.state == "running"),
            ).where(SweepTrial.sweep_id == sweep_id)
        ).one()
        live = s.scalar(
            select(func.count(Job.id))
            .join(SweepTrial, SweepTrial.job_id == Job.id)
            .where(SweepTrial.sweep_id == sweep_id, Job.state.not_in(TERMINAL_STATES))
        )
        if count >= sweep.trials_total and running == 0 and live == 0:
            s.execute(
                update(Sweep)
                .where(Sweep.id == sweep_id, Sweep.state == RUNNING_SWEEP)
                .values(state=FINISHED_SWEEP, finished_at=utcnow())
            )


def cancel_sweep(s: Session, sweep: Sweep) -> None:
    """No new trials; the running ones' jobs are cancelled (each keeps its checkpoint)."""
    s.execute(
        update(Sweep)
        .where(Sweep.id == sweep.id, Sweep.state == RUNNING_SWEEP)
        .values(state=CANCELLED_SWEEP, finished_at=utcnow())
    )
    for t in trials_of(s, sweep.id):
        if t.state != "running":
            continue
        _finish_trial(s, t, {"state": "failed", "error": "the sweep was cancelled"})
        job = s.get(Job, t.job_id) if t.job_id is not None else None
        if job is not None and job.state not in TERMINAL_STATES:
            lifecycle.request_cancel(s, job)


def publish(db: Database, queue: JobQueue, jobs: list[tuple[int, str]]) -> None:
    """Send the new jobs' messages; one the broker refused is sent by reconciliation."""
    for job_id, kind in jobs:
        try:
            queue.publish(job_id, kind)
        except Exception as e:
            log.warning("could not publish job %s: %s", job_id, e)
            with db.session() as s:
                lifecycle.mark_unsent(s, [job_id])


class SweepDriver:
    """The thread of `mimiclab serve` that advances every running sweep each poll."""

    def __init__(self, settings: Settings, db: Database, queue: JobQueue):
        self.settings, self.db, self.queue = settings, db, queue
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sweep-driver", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def tick(self) -> None:
        with self.db.read_session() as s:
            ids = list(s.scalars(select(Sweep.id).where(Sweep.state == RUNNING_SWEEP)))
        for sweep_id in ids:
            publish(self.db, self.queue, advance(self.db, self.settings, sweep_id))

    def _run(self) -> None:
        while not self._stopping.wait(max(self.settings.poll_interval_s, 0.2)):
            try:
                self.tick()
            except Exception:  # a busy or restarting database: the next poll tries again
                log.exception("sweep driver step failed")

    def stop(self) -> None:
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join(10)
