"""The database: jobs (the source of truth), their events, metrics, artifacts, workers, tokens.

Artifacts (clips, checkpoints, uploaded motions) have random opaque ids; their bytes live in
the database so any API process can serve them and any worker can resume from them.
"""

import secrets
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, deferred, mapped_column

# SQLite only auto-increments an INTEGER PRIMARY KEY; PostgreSQL gets a 64-bit sequence.
BigId = BigInteger().with_variant(Integer, "sqlite")

QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED = (
    "queued",
    "running",
    "succeeded",
    "failed",
    "cancelled",
)
JOB_STATES = (QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED)
TERMINAL_STATES = frozenset({SUCCEEDED, FAILED, CANCELLED})


def utcnow() -> datetime:
    return datetime.now(UTC)


def opaque_id() -> str:
    return secrets.token_hex(16)


class UTCDateTime(TypeDecorator):
    """Stored as naive UTC (SQLite has no time zones), returned as aware UTC."""

    impl = DateTime
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given; use an aware UTC datetime")
        return value.astimezone(UTC).replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        return None if value is None else value.replace(tzinfo=UTC)


class Base(DeclarativeBase):
    type_annotation_map = {datetime: UTCDateTime, dict[str, Any]: JSON, list[str]: JSON}


class ApiToken(Base):
    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)  # sha256 hex
    prefix: Mapped[str] = mapped_column(String(16))  # shown in listings, not a secret
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_used_at: Mapped[datetime | None]
    revoked_at: Mapped[datetime | None]


class Experiment(Base):
    __tablename__ = "experiments"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    tags: Mapped[list[str]] = mapped_column(default=list)
    notes: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Worker(Base):
    __tablename__ = "workers"

    id: Mapped[str] = mapped_column(String(255), primary_key=True)  # Celery node name
    hostname: Mapped[str] = mapped_column(String(255))
    pid: Mapped[int]
    state: Mapped[str] = mapped_column(String(16))  # online | stopping | offline
    concurrency: Mapped[int] = mapped_column(default=1)
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    heartbeat_at: Mapped[datetime] = mapped_column(default=utcnow)
    queues: Mapped[str | None] = mapped_column(String(64))  # "cpu", "gpu" or "cpu,gpu"
    device: Mapped[str | None] = mapped_column(String(200))  # "cpu: 2 cores", "cuda: NAME"
    memory_bytes: Mapped[int | None] = mapped_column(BigInteger)


class Job(Base):
    __tablename__ = "jobs"
    __table_args__ = (Index("ix_jobs_state_created", "state", "created_at"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(64), index=True)
    name: Mapped[str | None] = mapped_column(String(200))
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="SET NULL"), index=True
    )
    config: Mapped[dict[str, Any]]
    state: Mapped[str] = mapped_column(String(16), default=QUEUED)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    enqueued_at: Mapped[datetime | None]  # last time a message was sent for it
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    heartbeat_at: Mapped[datetime | None]
    attempts: Mapped[int] = mapped_column(default=0)
    max_attempts: Mapped[int] = mapped_column(default=3)
    cancel_requested: Mapped[bool] = mapped_column(default=False)
    worker_id: Mapped[str | None] = mapped_column(String(255))
    pid: Mapped[int | None]  # the job's process group on worker_id
    progress_done: Mapped[float | None] = mapped_column(Float)
    progress_total: Mapped[float | None] = mapped_column(Float)
    progress_unit: Mapped[str | None] = mapped_column(String(32))
    checkpoint_step: Mapped[int | None] = mapped_column(BigInteger)
    error: Mapped[str | None] = mapped_column(Text)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    source_job_id: Mapped[int | None] = mapped_column(ForeignKey("jobs.id", ondelete="SET NULL"))
    # the submitting client's Idempotency-Key: a repeated submit returns this job
    idempotency_key: Mapped[str | None] = mapped_column(String(200), unique=True, index=True)
    # SHA-256 of that submit's body: a repeat with another body is refused
    idempotency_digest: Mapped[str | None] = mapped_column(String(64))
    # who the job is, beyond its id (which a fresh database hands out again): it names the
    # run directory and is recorded in it. None: a job from before migration 0005.
    uid: Mapped[str | None] = mapped_column(
        String(32), unique=True, index=True, default=lambda: secrets.token_hex(16)
    )

    @property
    def run_name(self) -> str:
        """The run directory's name under the runs folder."""
        return str(self.id) if self.uid is None else f"{self.id}-{self.uid[:12]}"


class JobEvent(Base):
    __tablename__ = "job_events"

    id: Mapped[int] = mapped_column(BigId, primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    at: Mapped[datetime] = mapped_column(default=utcnow)
    type: Mapped[str] = mapped_column(String(32))
    attempt: Mapped[int] = mapped_column(default=0)
    message: Mapped[str] = mapped_column(Text, default="")


class Metric(Base):
    __tablename__ = "metrics"
    __table_args__ = (
        UniqueConstraint("job_id", "name", "step", name="uq_metrics_job_name_step"),
        Index("ix_metrics_job_id_id", "job_id", "id"),  # the live stream reads by row id
    )

    id: Mapped[int] = mapped_column(BigId, primary_key=True)  # the SSE event id
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(200))
    step: Mapped[int] = mapped_column(BigInteger)
    wall_time: Mapped[float] = mapped_column(Float)
    value: Mapped[float] = mapped_column(Float)


class MetricRollup(Base):
    """Sums of a series' rows over aligned step buckets [bucket * width, (bucket + 1) * width),
    kept by the ingest (backend.metricstore), so a long series is read at max_points from
    thousands of rows instead of millions."""

    __tablename__ = "metric_rollups"

    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    name: Mapped[str] = mapped_column(String(200), primary_key=True)
    width: Mapped[int] = mapped_column(primary_key=True)
    bucket: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    count: Mapped[int] = mapped_column(BigInteger)
    sum_step: Mapped[float] = mapped_column(Float)
    sum_wall: Mapped[float] = mapped_column(Float)
    sum_value: Mapped[float] = mapped_column(Float)
    min_value: Mapped[float] = mapped_column(Float)
    max_value: Mapped[float] = mapped_column(Float)


class Clip(Base):
    __tablename__ = "clips"
    __table_args__ = (UniqueConstraint("job_id", "name", name="uq_clips_job_name"),)

    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=opaque_id)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    size: Mapped[int] = mapped_column(BigInteger)
    sha256: Mapped[str] = mapped_column(String(64))
    video: Mapped[bytes] = deferred(mapped_column(LargeBinary, nullable=False))
    poster: Mapped[bytes | None] = deferred(mapped_column(LargeBinary))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Checkpoint(Base):
    """A job's checkpoints as they arrive; the retention policy (backend.retention) deletes
    the ones it need not keep, so `seq` (1, 2, ... in order of arrival) keeps counting."""

    __tablename__ = "checkpoints"
    __table_args__ = (UniqueConstraint("job_id", "filename", name="uq_checkpoints_job_file"),)

    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=opaque_id)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    step: Mapped[int] = mapped_column(BigInteger)
    seq: Mapped[int]
    eval_value: Mapped[float | None] = mapped_column(Float)  # the run's evaluation at `step`
    filename: Mapped[str] = mapped_column(String(200))
    size: Mapped[int] = mapped_column(BigInteger)
    sha256: Mapped[str] = mapped_column(String(64))
    data: Mapped[bytes] = deferred(mapped_column(LargeBinary, nullable=False))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class MotionUpload(Base):
    __tablename__ = "motions"

    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=opaque_id)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    text: Mapped[str] = deferred(mapped_column(Text, nullable=False))  # the DeepMimic clip file
    size: Mapped[int]
    num_frames: Mapped[int]
    duration: Mapped[float] = mapped_column(Float)
    loop: Mapped[str] = mapped_column(String(8))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    # a BVH import's quality report (mimic.motion.bvh_import); None: a DeepMimic clip upload
    import_report: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # the source skeleton at the viewer's instants ({joint_names, parents, frames}): the
    # largest part of a row, loaded only by a motion's detail
    source_frames: Mapped[dict[str, Any] | None] = deferred(mapped_column(JSON))


class Sweep(Base):
    """A search over a job kind's config space (mimic.sweeps); its trials are ordinary jobs,
    created by the sweep driver (backend.sweeps) up to the spec's concurrency."""

    __tablename__ = "sweeps"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str | None] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(64))
    spec: Mapped[dict[str, Any]]  # the sweep file as validated (mimic.sweeps.spec.SweepSpec)
    base_config: Mapped[dict[str, Any]]  # the base job's config, references resolved
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="SET NULL"), index=True
    )
    state: Mapped[str] = mapped_column(String(16), default="running", index=True)
    trials_total: Mapped[int]  # what the budget (or the grid) allows
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]


class SweepTrial(Base):
    """Trial `number` of a sweep: its point, its seed, its job and what came of it. The row
    and its job are made in one transaction, and (sweep_id, number) is unique: a trial is
    created once, whoever races to create it."""

    __tablename__ = "sweep_trials"
    __table_args__ = (UniqueConstraint("sweep_id", "number", name="uq_sweep_trials_number"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    sweep_id: Mapped[int] = mapped_column(ForeignKey("sweeps.id", ondelete="CASCADE"), index=True)
    number: Mapped[int]
    params: Mapped[dict[str, Any]]  # dotted config path -> value
    seed: Mapped[int] = mapped_column(BigInteger)
    job_id: Mapped[int | None] = mapped_column(
        ForeignKey("jobs.id", ondelete="SET NULL"), index=True
    )
    state: Mapped[str] = mapped_column(String(16), default="running")  # running|complete|...
    value: Mapped[float | None] = mapped_column(Float)  # the objective
    intermediate: Mapped[dict[str, Any]] = mapped_column(default=dict)  # str(step) -> value
    pruner_attrs: Mapped[dict[str, Any]] = mapped_column(default=dict)
    pruned_step: Mapped[int | None] = mapped_column(BigInteger)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]


class SigninCode(Base):
    """A one-time code of a sign-in link (backend/auth.py): exchanged once, before it expires,
    for a new token of the dashboard that presents it. Only its digest is stored."""

    __tablename__ = "signin_codes"

    id: Mapped[int] = mapped_column(primary_key=True)
    code_hash: Mapped[str] = mapped_column(String(64), unique=True)  # sha256 hex
    name: Mapped[str] = mapped_column(String(200))  # of the token it becomes
    expires_at: Mapped[datetime]
    used_at: Mapped[datetime | None]
