"""Service settings from the environment: embedded defaults, PostgreSQL/Redis by URL.

Embedded (nothing set): SQLite in WAL mode and a filesystem Celery transport, both under
$MIMICLAB_HOME (default ~/.mimiclab). DATABASE_URL and BROKER_URL switch to a server database
and broker; every other knob is MIMICLAB_<NAME>.
"""

import os
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="MIMICLAB_", extra="ignore")

    home: Path = Field(default_factory=lambda: Path.home() / ".mimiclab")
    host: str = "127.0.0.1"
    port: int = 8000
    database_url: str | None = Field(
        None, validation_alias=AliasChoices("DATABASE_URL", "MIMICLAB_DATABASE_URL")
    )
    broker_url: str | None = Field(
        None, validation_alias=AliasChoices("BROKER_URL", "MIMICLAB_BROKER_URL")
    )
    queue: str = "mimiclab"
    # the job queues a worker consumes: "cpu" (every job but those asking for CUDA) and
    # "gpu" (jobs with `device: cuda`); None: both where torch sees a CUDA device, else cpu
    worker_queues: list[Literal["cpu", "gpu"]] | None = None

    # worker: supervision of `mimic job run` subprocesses
    poll_interval_s: float = Field(0.5, gt=0, description="supervisor loop: ingest, heartbeat")
    heartbeat_stale_s: float = Field(60.0, gt=0, description="running job lost after")
    reconcile_interval_s: float = Field(15.0, gt=0)
    requeue_grace_s: float = Field(30.0, ge=0, description="queued message lost after")
    cancel_grace_s: float = Field(30.0, ge=0, description="SIGTERM -> SIGKILL of the job's group")
    max_attempts: int = Field(3, ge=1)
    home_retry_wait_s: float = Field(
        60.0, ge=0, description="a run the home could not take waits this long for it, then retries"
    )
    worker_concurrency: int = Field(1, ge=1)
    eval_clips: bool = Field(True, description="render a clip at each checkpoint of `train`")
    eval_clip_seconds: float = Field(5.0, gt=0, le=120)
    eval_clip_timeout_s: float = Field(600.0, gt=0)
    # clip cadence and budget (worker.evalclips): each clip is a fresh process that renders
    eval_clip_min_interval_s: float = Field(
        600.0, ge=0, description="seconds between the starts of two clips of a job"
    )
    eval_clip_every: int = Field(1, ge=1, description="new checkpoints between two clips")
    eval_clip_max: int = Field(12, ge=1, description="clips per job, the final one's included")
    # checkpoint retention in the database (backend.retention), applied as checkpoints arrive
    checkpoint_keep_last: int = Field(3, ge=1, description="keep a job's newest N checkpoints")
    checkpoint_keep_every: int = Field(
        10, ge=0, description="and every Kth checkpoint a job wrote (0: none)"
    )
    checkpoint_keep_best: bool = Field(True, description="and the best one by its evaluation")
    checkpoint_best_metric: str = Field(
        "return.mean", min_length=1, description="dotted key of the run's eval/iter_<step>.json"
    )
    checkpoint_best_mode: Literal["max", "min"] = "max"
    # longer than any job may run: Redis must never redeliver the message of a running job
    visibility_timeout_s: int = 30 * 24 * 3600

    # API limits and allowlists
    allowed_hosts: list[str] = ["127.0.0.1", "localhost", "::1"]
    cors_origins: list[str] = []
    max_request_bytes: int = 1 << 20
    max_upload_bytes: int = 4 << 20
    max_config_bytes: int = Field(
        64 << 10, ge=1024, description="a submitted job config, as compact JSON (413 above)"
    )
    sse_poll_s: float = Field(
        0.1, gt=0, description="how often a job's live streams look for rows (one read for all)"
    )
    sse_max_streams_per_token: int = Field(
        16, ge=1, description="live streams a token may hold open in one API process (429 above)"
    )
    sse_keepalive_s: float = Field(15.0, gt=0)
    frontend_dir: Path = Path(__file__).resolve().parents[1] / "frontend" / "dist"
    # may a submitted config name files of the server (a clip path)? Default: only embedded,
    # where the server is the researcher's own machine and single-user.
    allow_server_paths: bool | None = None

    # load and supervision
    api_max_inflight: int = Field(
        16, ge=1, description="API requests served at once; more wait in the event loop"
    )
    api_queue_timeout_s: float = Field(
        15.0, gt=0, description="a request waiting longer for its turn gets 503 + Retry-After"
    )
    api_body_timeout_s: float = Field(
        10.0, gt=0, description="a request body must arrive within this (408 otherwise)"
    )
    db_pool_size: int = Field(24, ge=1, description="connections per process, and as many more")
    sqlite_busy_timeout_s: float = Field(10.0, gt=0, description="wait for SQLite's write lock")
    run_memory_limit_mb: int = Field(
        default_factory=lambda: _default_run_memory_mb(),
        ge=0,
        description="resident memory of all of a run's processes together, renders included "
        "(the supervisor fails the job above it; each process also gets it as RLIMIT_DATA); "
        "0: none",
    )
    motion_check_timeout_s: float = Field(
        120.0,
        ge=0,
        le=3600,
        description="a BVH upload's open-loop PD-tracking check (a child process: "
        "backend/pd_check.py) is given up after this; 0: uploads skip the check",
    )
    # per-job quotas (worker.quotas): a job over one fails, naming it; 0: none
    job_max_run_dir_mb: int = Field(20 << 10, ge=0, description="bytes of a job's run directory")
    job_max_checkpoints_per_min: int = Field(
        60, ge=0, description="checkpoints a run may write within any 60 s"
    )
    job_max_metric_rows: int = Field(
        5_000_000, ge=0, description="metric rows a job may store over all its attempts"
    )
    worker_restart_backoff_max_s: float = Field(
        30.0, gt=0, description="`serve` restarts a dead worker after 1, 2, 4, ... s up to this"
    )

    @property
    def server_paths_allowed(self) -> bool:
        if self.allow_server_paths is not None:
            return self.allow_server_paths
        return self.database_url is None

    def queue_name(self, kind: str) -> str:
        """The broker queue of "cpu" or "gpu" jobs."""
        return self.queue if kind == "cpu" else f"{self.queue}.gpu"

    @property
    def runs_dir(self) -> Path:
        return self.home / "runs"

    def run_dir(self, job) -> Path:
        """The run directory of a job row (backend.models.Job)."""
        return self.runs_dir / job.run_name

    @property
    def db_url(self) -> str:
        return self.database_url or f"sqlite:///{self.home / 'mimiclab.db'}"

    @property
    def broker(self) -> str:
        return self.broker_url or "filesystem://"

    @property
    def embedded_broker(self) -> bool:
        return self.broker.startswith("filesystem://")

    @property
    def broker_folder(self) -> Path:
        return self.home / "broker"


def unwritable(folder: Path) -> str | None:
    """Why no file can be made in folder now (a probe file, made and removed); None: it can."""
    try:
        fd, name = tempfile.mkstemp(prefix=".probe-", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        return f"{type(e).__name__}: {e}"
    return None


def _default_run_memory_mb() -> int:
    """Three quarters of the machine's memory: one run cannot take all of it."""
    pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    return int(pages * size * 0.75) >> 20


@lru_cache
def get_settings() -> Settings:
    return Settings()
