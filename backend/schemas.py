"""Request and response bodies of the REST API."""

from datetime import datetime
from typing import Annotated, Any, Literal

from fastapi import Path
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, computed_field

from mimic.sweeps.spec import SweepSpec


def _no_nul(value: str) -> str:
    if "\x00" in value:
        raise ValueError("text must not contain NUL characters")
    return value


Text = Annotated[str, AfterValidator(_no_nul)]
Name = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_no_nul)]
INT32_MAX = 2**31 - 1
INT64 = 2**63 - 1
JobState = Literal["queued", "running", "succeeded", "failed", "cancelled"]
RowId = Annotated[int, Path(ge=1, le=INT32_MAX)]
OpaqueId = Annotated[str, Path(pattern=r"^[0-9a-f]{32}$")]


class Progress(BaseModel):
    """As the run reports it, against the limit that binds (iterations, seconds, samples...)."""

    done: float | None
    total: float | None
    unit: str | None

    @computed_field(description="done / total in [0, 1]; null while either is unknown")
    @property
    def fraction(self) -> float | None:
        if self.done is None or not self.total or self.total <= 0:
            return None
        return min(1.0, max(0.0, self.done / self.total))


class JobSubmit(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: Text = Field(max_length=64, description="a kind from GET /api/kinds")
    config: dict[str, Any] = Field(default_factory=dict, description="validated by the kind")
    name: Name | None = None
    experiment_id: int | None = Field(None, ge=1, le=INT32_MAX)
    max_attempts: int | None = Field(None, ge=1, le=100)


class JobClone(BaseModel):
    model_config = ConfigDict(extra="forbid")

    overrides: dict[str, Any] = Field(
        default_factory=dict, description="merged into the source config (nested mappings merge)"
    )
    name: Name | None = None
    experiment_id: int | None = Field(None, ge=1, le=INT32_MAX)


class JobSummary(BaseModel):
    """A job as lists show it: without its config (the detail has it)."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    kind: str
    name: str | None
    run_name: str = Field(description="its run directory under the home's runs/ folder")
    experiment_id: int | None
    state: str
    cancel_requested: bool
    attempts: int
    max_attempts: int
    worker_id: str | None
    progress: Progress
    checkpoint_step: int | None
    error: str | None
    result: dict[str, Any] | None
    source_job_id: int | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    queued_s: float | None = Field(description="created -> first start")
    run_s: float | None = Field(description="first start -> finish (or now)")


class JobOut(JobSummary):
    config: dict[str, Any] = Field(description="as validated and resolved at submit")


class JobEventOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    at: datetime
    type: str
    attempt: int
    message: str


class Storage(BaseModel):
    """What a job's artifacts take in the database (checkpoints after retention)."""

    checkpoints: int
    checkpoint_bytes: int
    clips: int
    clip_bytes: int = Field(description="videos and posters")
    total_bytes: int


class JobDetail(JobOut):
    events: list[JobEventOut]
    storage: Storage


class JobPage(BaseModel):
    items: list[JobSummary]
    total: int
    limit: int
    offset: int


class KindOut(BaseModel):
    name: str
    description: str
    config_schema: dict[str, Any]


class ExperimentIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Name
    tags: list[Annotated[Text, Field(max_length=64)]] = Field(default_factory=list, max_length=50)
    notes: Annotated[Text, Field(max_length=100_000)] = ""


class ExperimentPatch(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Name | None = None
    tags: list[Annotated[Text, Field(max_length=64)]] | None = Field(None, max_length=50)
    notes: Annotated[Text, Field(max_length=100_000)] | None = None


class ExperimentOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    tags: list[str]
    notes: str
    created_at: datetime
    jobs: dict[str, int] = Field(default_factory=dict, description="job count per state")


class MetricSeries(BaseModel):
    name: str
    count: int = Field(description="rows in the requested step range")
    downsampled: bool
    step: list[float] = Field(description="bucket mean step when downsampled")
    wall_time: list[float]
    value: list[float] = Field(description="bucket mean when downsampled")
    min: list[float]
    max: list[float]
    n: list[int] = Field(description="rows in each point's bucket (1 when not downsampled)")


class MetricsOut(BaseModel):
    job_id: int
    series: list[MetricSeries]


class MetricNameOut(BaseModel):
    name: str
    count: int
    last_step: int


class ClipOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: str
    job_id: int
    name: str
    size: int
    created_at: datetime
    video_url: str
    poster_url: str | None


class CheckpointOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: str
    job_id: int
    step: int
    filename: str
    size: int
    sha256: str
    created_at: datetime
    download_url: str


class MotionOut(BaseModel):
    name: str
    source: str = Field(description="shipped | uploaded (a clip file) | imported (a BVH file)")
    id: str | None = None
    num_frames: int
    duration: float
    loop: str


class SourceSkeleton(BaseModel):
    """The BVH joints that drive humanoid joints (named after those), scaled and y up."""

    joint_names: list[str]
    parents: list[int]
    frames: list[list[list[float]]] = Field(description="[frame][joint] = [x, y, z], y up")


class MotionDetail(MotionOut):
    fps: float
    joint_names: list[str]
    parents: list[int]
    frames: list[list[list[float]]] = Field(description="[frame][joint] = [x, y, z], y up")
    import_report: dict[str, Any] | None = Field(
        None, description="an imported BVH's quality report (mimic.motion.bvh_import)"
    )
    source_skeleton: SourceSkeleton | None = Field(
        None, description="an imported BVH's source joints at the instants of `frames`"
    )


class WorkerOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: str
    hostname: str
    pid: int
    state: str
    concurrency: int
    started_at: datetime
    heartbeat_at: datetime
    running_jobs: list[int]
    queues: list[str] = Field(description="job queues it consumes: cpu, gpu")
    device: str | None = Field(description="what it runs jobs on, e.g. 'cuda: NVIDIA H100'")
    memory_bytes: int | None = Field(description="that device's memory (a CPU: the machine's)")


class SweepSubmit(SweepSpec):
    """A sweep file (mimic.sweeps.spec, docs/sweeps.md) and where its trials are filed."""

    experiment_id: int | None = Field(None, ge=1, le=INT32_MAX)


class SweepTrialOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    number: int
    params: dict[str, Any]
    seed: int
    job_id: int | None
    job_state: str | None = Field(description="its job's state (null: no job was made)")
    state: str = Field(description="running | complete | pruned | failed")
    value: float | None = Field(description="the objective (complete trials)")
    pruned_step: int | None
    last_step: int | None = Field(description="the last step of its intermediate metric")
    error: str | None


class SweepOut(BaseModel):
    id: int
    name: str | None
    kind: str
    state: str = Field(description="running | finished | cancelled")
    experiment_id: int | None
    trials_total: int
    trials: dict[str, int] = Field(description="trial count per state")
    objective: dict[str, Any]
    best: SweepTrialOut | None
    created_at: datetime
    finished_at: datetime | None


class SweepDetail(SweepOut):
    spec: dict[str, Any]
    base_config: dict[str, Any]
    trial_list: list[SweepTrialOut]
    importances: dict[str, float] = Field(description="per space field, summing to 1")


class GroupCurve(BaseModel):
    label: str
    params: dict[str, Any] = Field(default_factory=dict)
    job_ids: list[int]
    runs: int = Field(description="runs with points (those the curve is made of)")
    x: list[float]
    center: list[float] = Field(description="mean or IQM across the runs")
    low: list[float] = Field(description="bootstrap 95 % confidence band")
    high: list[float]


# -- the dashboard's (backend/routes/dashboard.py) and the policies page's ---------------


class JobRow(BaseModel):
    id: int
    kind: str
    name: str | None
    experiment_id: int | None
    state: str
    cancel_requested: bool
    attempts: int
    max_attempts: int
    progress: Progress
    motion: str | None
    created_at: datetime
    run_s: float | None


class JobTable(BaseModel):
    items: list[JobRow]
    total: int
    counts: dict[str, int] = {}
    kinds: list[str] = []


class MetricCursor(BaseModel):
    last_id: int = Field(description="the newest metric row id of the job (0: none yet)")


class EvalRecord(BaseModel):
    name: str
    iteration: int | None
    samples: int | None
    summary: dict[str, float]


class PolicyFigures(BaseModel):
    """The sidecar evaluation's means (null where it did not measure one)."""

    episodes: int | None = None
    falls: int | None = Field(None, description="episodes that ended early (fell)")
    success_rate: float | None = Field(None, description="PHC / ProtoMotions success, 0..1")
    mpjpe_mm: float | None = Field(None, description="global mean per-joint position error")
    pose_error: float | None = Field(None, description="DeepMimic pose error (m)")
    dtw_cost: float | None = None
    episode_length: float | None = Field(None, description="steps per episode")


class PolicyOut(BaseModel):
    name: str
    reference: str = Field(description="how a job config names it: policy:NAME")
    size_bytes: int
    env_id: str | None = Field(description="the env it acts in (from the sidecar)")
    metadata: dict[str, Any] | None = Field(
        description="the sidecar policies/NAME.json as written (config, seed, samples, "
        "wall-clock, evaluation); null when it is missing or unreadable"
    )
    problem: str | None = Field(None, description="why the metadata is missing")
    figures: PolicyFigures = Field(default_factory=PolicyFigures)
    clip: ClipOut | None = Field(None, description="the newest clip a play job made of it")
