"""Jobs: submit (validated by the engine's schema), list, detail, cancel, retry, clone."""

import copy
import hashlib
import json
from typing import Annotated, Any

from fastapi import APIRouter, Header, HTTPException, Query, Response
from pydantic import ValidationError
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, defer

from backend import lifecycle, references
from backend.deps import AppSettings, DbSession, Queue, job_or_404
from backend.models import Checkpoint, Clip, Experiment, Job, JobEvent, utcnow
from backend.queue import queue_kinds
from backend.schemas import (
    INT32_MAX,
    JobClone,
    JobDetail,
    JobEventOut,
    JobOut,
    JobPage,
    JobState,
    JobSubmit,
    JobSummary,
    KindOut,
    Progress,
    RowId,
    Storage,
)
from backend.settings import Settings
from mimic.jobs import job_kinds
from mimic.jobs.runner import host_misfit
from mimic.runs.rundir import RunDir

router = APIRouter(tags=["jobs"])


def job_out(job: Job, model: type[JobSummary] = JobOut) -> dict[str, Any]:
    """The fields of `model` (a list's JobSummary reads no config)."""
    now = utcnow()
    queued_s = run_s = None
    if job.started_at is not None:
        queued_s = (job.started_at - job.created_at).total_seconds()
        run_s = ((job.finished_at or now) - job.started_at).total_seconds()
    fields = {c: getattr(job, c) for c in model.model_fields if hasattr(Job, c)}
    fields.update(
        progress=Progress(done=job.progress_done, total=job.progress_total, unit=job.progress_unit),
        queued_s=queued_s,
        run_s=run_s,
    )
    return fields


def validation_detail(e: ValidationError, prefix: tuple[str, ...]) -> list[dict[str, Any]]:
    errors = json.loads(e.json(include_url=False))
    for err in errors:
        err["loc"] = [*prefix, *err["loc"]]
    return errors


def validated_config(
    s: Session, settings: Settings, kind: str, config: dict[str, Any]
) -> dict[str, Any]:
    """The resolved config (references to stored artifacts made files, defaults filled in);
    422 naming the field otherwise."""
    kinds = job_kinds()
    if kind not in kinds:
        msg = f"unknown job kind {kind!r}; known kinds: {', '.join(kinds)}"
        raise HTTPException(422, [{"loc": ["body", "kind"], "msg": msg, "type": "value_error"}])
    try:
        config = references.resolve(
            s, settings.home, config, kind, allow_paths=settings.server_paths_allowed
        )
    except references.UnknownReference as e:
        loc = ["body", "config", *e.loc]
        raise HTTPException(422, [{"loc": loc, "msg": e.msg, "type": "value_error"}]) from None
    try:
        model = kinds[kind].config_model.model_validate(config)
    except ValidationError as e:
        raise HTTPException(422, validation_detail(e, ("body", "config"))) from None
    # embedded, the worker is this machine: its cores are known here (elsewhere the run
    # refuses the config itself, exit status 2)
    if settings.database_url is None and (misfit := host_misfit(model)):
        loc = ["body", "config", *misfit[0]]
        raise HTTPException(422, [{"loc": loc, "msg": misfit[1], "type": "value_error"}])
    return model.model_dump(mode="json")


def check_config_size(settings: Settings, config: dict[str, Any], field: str) -> None:
    """A config is stored with its job and sent with its detail: bounded (413 naming it)."""
    size = len(json.dumps(config, separators=(",", ":")).encode())
    if size > settings.max_config_bytes:
        msg = f"{field} is {size} bytes of JSON; the limit is {settings.max_config_bytes}"
        raise HTTPException(413, [{"loc": ["body", field], "msg": msg, "type": "too_large"}])


def check_experiment(s: Session, experiment_id: int | None) -> None:
    if experiment_id is not None and s.get(Experiment, experiment_id) is None:
        msg = f"no experiment {experiment_id}"
        raise HTTPException(
            422, [{"loc": ["body", "experiment_id"], "msg": msg, "type": "value_error"}]
        )


def enqueue(s: Session, queue, job_id: int) -> None:
    """Commit the job, then publish; if the broker is down, reconciliation publishes later."""
    s.commit()
    try:
        queue.publish(job_id, queue_kinds(s, [job_id])[job_id])
    except Exception:
        lifecycle.mark_unsent(s, [job_id])


@router.get("/kinds")
def list_kinds() -> list[KindOut]:
    return [
        KindOut(
            name=k.name, description=k.description, config_schema=k.config_model.model_json_schema()
        )
        for k in job_kinds().values()
    ]


IdempotencyKey = Annotated[
    str | None,
    Header(
        min_length=1,
        max_length=200,
        pattern=r"^[\x21-\x7e]+$",
        description="a client's key for this submit: a repeat returns the first job (200)",
    ),
]


def body_digest(body: JobSubmit) -> str:
    """What a repeat of an Idempotency-Key must send again: the same submit."""
    doc = json.dumps(body.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(doc.encode()).hexdigest()


def repeat_of(s: Session, key: str, digest: str) -> Job | None:
    """The job this key made, or None; 422 when that submit's body was another."""
    job = s.scalar(select(Job).where(Job.idempotency_key == key))
    if job is not None and job.idempotency_digest not in (None, digest):
        msg = (
            f"Idempotency-Key {key!r} was used for job {job.id} with another body; "
            "repeat that submit unchanged or use a new key"
        )
        loc = ["header", "idempotency-key"]
        raise HTTPException(422, [{"loc": loc, "msg": msg, "type": "idempotency_mismatch"}])
    return job


@router.post(
    "/jobs",
    status_code=201,
    responses={
        200: {"description": "a repeat of an Idempotency-Key: the job it first made"},
        413: {"description": "config over max_config_bytes"},
        422: {"description": "invalid kind or config, or a key reused with another body"},
    },
)
def submit_job(
    body: JobSubmit,
    s: DbSession,
    settings: AppSettings,
    queue: Queue,
    response: Response,
    idempotency_key: IdempotencyKey = None,
) -> JobOut:
    digest = body_digest(body) if idempotency_key is not None else None
    if idempotency_key is not None and (first := repeat_of(s, idempotency_key, digest)):
        response.status_code = 200
        return JobOut(**job_out(first))
    check_config_size(settings, body.config, "config")
    config = validated_config(s, settings, body.kind, body.config)
    check_experiment(s, body.experiment_id)
    try:
        job = lifecycle.create_job(
            s,
            body.kind,
            config,
            max_attempts=body.max_attempts or settings.max_attempts,
            name=body.name,
            experiment_id=body.experiment_id,
            idempotency_key=idempotency_key,
            idempotency_digest=digest,
        )
    except IntegrityError:  # the same key, submitted at the same moment: that one stands
        s.rollback()
        first = repeat_of(s, idempotency_key, digest) if idempotency_key is not None else None
        if first is None:
            raise
        response.status_code = 200
        return JobOut(**job_out(first))
    enqueue(s, queue, job.id)
    return JobOut(**job_out(job))


@router.get("/jobs")
def list_jobs(
    s: DbSession,
    state: Annotated[JobState | None, Query()] = None,
    kind: Annotated[str | None, Query(max_length=64)] = None,
    experiment_id: Annotated[int | None, Query(ge=1, le=INT32_MAX)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=INT32_MAX)] = 0,
) -> JobPage:
    cond = []
    if state is not None:
        cond.append(Job.state == state)
    if kind is not None:
        cond.append(Job.kind == kind)
    if experiment_id is not None:
        cond.append(Job.experiment_id == experiment_id)
    total = s.scalar(select(func.count(Job.id)).where(*cond)) or 0
    jobs = s.scalars(
        select(Job)
        .options(defer(Job.config))  # a page of configs could be megabytes
        .where(*cond)
        .order_by(Job.id.desc())
        .limit(limit)
        .offset(offset)
    ).all()
    items = [JobSummary(**job_out(j, JobSummary)) for j in jobs]
    return JobPage(items=items, total=total, limit=limit, offset=offset)


def storage(s: Session, job_id: int) -> Storage:
    ckpts, ckpt_bytes = s.execute(
        select(func.count(Checkpoint.id), func.coalesce(func.sum(Checkpoint.size), 0)).where(
            Checkpoint.job_id == job_id
        )
    ).one()
    clip_size = Clip.size + func.coalesce(func.length(Clip.poster), 0)
    clips, clip_bytes = s.execute(
        select(func.count(Clip.id), func.coalesce(func.sum(clip_size), 0)).where(
            Clip.job_id == job_id
        )
    ).one()
    return Storage(
        checkpoints=ckpts,
        checkpoint_bytes=ckpt_bytes,
        clips=clips,
        clip_bytes=clip_bytes,
        total_bytes=ckpt_bytes + clip_bytes,
    )


@router.get("/jobs/{job_id}")
def get_job(job_id: RowId, s: DbSession) -> JobDetail:
    job = job_or_404(s, job_id)
    events = s.scalars(select(JobEvent).where(JobEvent.job_id == job_id).order_by(JobEvent.id))
    return JobDetail(
        **job_out(job),
        events=[JobEventOut.model_validate(e) for e in events],
        storage=storage(s, job_id),
    )


@router.post("/jobs/{job_id}/cancel", responses={409: {"description": "already finished"}})
def cancel_job(job_id: RowId, s: DbSession) -> JobOut:
    job = job_or_404(s, job_id)
    try:
        lifecycle.request_cancel(s, job)
    except lifecycle.TransitionError as e:
        raise HTTPException(409, str(e)) from None
    s.flush()
    s.refresh(job)
    return JobOut(**job_out(job))


@router.post("/jobs/{job_id}/retry", responses={409: {"description": "not failed or cancelled"}})
def retry_job(job_id: RowId, s: DbSession, settings: AppSettings, queue: Queue) -> JobOut:
    job = job_or_404(s, job_id)
    try:
        lifecycle.retry(s, job, settings.max_attempts)
    except lifecycle.TransitionError as e:
        raise HTTPException(409, str(e)) from None
    enqueue(s, queue, job_id)
    s.refresh(job)
    return JobOut(**job_out(job))


def merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


@router.post("/jobs/{job_id}/clone", status_code=201, responses={422: {"description": "invalid"}})
def clone_job(
    job_id: RowId, body: JobClone, s: DbSession, settings: AppSettings, queue: Queue
) -> JobOut:
    source = job_or_404(s, job_id)
    merged = merge(source.config, body.overrides)
    check_config_size(settings, merged, "overrides")
    config = validated_config(s, settings, source.kind, merged)
    experiment_id = body.experiment_id if body.experiment_id is not None else source.experiment_id
    check_experiment(s, experiment_id)
    job = lifecycle.create_job(
        s,
        source.kind,
        config,
        max_attempts=settings.max_attempts,
        name=body.name or source.name,
        experiment_id=experiment_id,
        source_job_id=source.id,
    )
    enqueue(s, queue, job.id)
    return JobOut(**job_out(job))


@router.get(
    "/jobs/{job_id}/log", response_class=Response, responses={200: {"content": {"text/plain": {}}}}
)
def job_log(job_id: RowId, s: DbSession, settings: AppSettings) -> Response:
    """The run's console output (the last 64 KiB), where this API shares the workers' disk."""
    path = RunDir(settings.run_dir(job_or_404(s, job_id))).log_file
    if not path.exists():
        return Response("", media_type="text/plain")
    with path.open("rb") as f:
        size = path.stat().st_size
        f.seek(max(0, size - 65536))
        return Response(f.read(), media_type="text/plain")
