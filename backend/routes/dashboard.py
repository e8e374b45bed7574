"""What the dashboard reads beyond the core API: a slim, searchable jobs table, where to start
following a job's metric stream, and a run's evaluation records.

The table leaves out configs (a train config is a few KB; a page of them would dominate the
response) and reports each job's motion instead, read out of the config by the database, so it
stays fast with many thousands of jobs.
"""

import json
import re
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query
from fastapi import Path as PathParam
from sqlalchemy import String, cast, func, or_, select
from sqlalchemy.orm import defer

from backend.deps import AppSettings, DbSession, job_or_404
from backend.models import Job, Metric
from backend.routes.jobs import job_out
from backend.schemas import (
    INT32_MAX,
    EvalRecord,
    JobRow,
    JobState,
    JobSummary,
    JobTable,
    MetricCursor,
    RowId,
    Text,
)
from mimic.runs.rundir import RunDir

router = APIRouter(tags=["dashboard"])


# The clip a job imitates or plays: `motion` of a render job, `env.kwargs.motion` of a
# training run, read out of the config by the database (the table never loads a config).
MOTION = func.coalesce(
    func.nullif(Job.config["motion"].as_string(), ""),
    Job.config[("env", "kwargs", "motion")].as_string(),
)


def motion_name(value: str | None) -> str | None:
    """A resolved file path is shown by its file name."""
    if not value:
        return None
    return Path(value).stem.removeprefix("humanoid3d_") if "/" in value else value


def _int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _like(q: str) -> str:
    escaped = q.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return f"%{escaped.lower()}%"


@router.get("/dashboard/jobs")
def job_table(
    s: DbSession,
    q: Annotated[
        Text | None, Query(max_length=200, description="#id, or text in the name, kind or config")
    ] = None,
    state: Annotated[JobState | None, Query()] = None,
    kind: Annotated[Text | None, Query(max_length=64)] = None,
    experiment_id: Annotated[int | None, Query(ge=1, le=INT32_MAX)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=INT32_MAX)] = 0,
) -> JobTable:
    cond = []
    if kind:
        cond.append(Job.kind == kind)
    if experiment_id is not None:
        cond.append(Job.experiment_id == experiment_id)
    q = (q or "").strip()
    if re.fullmatch(r"#\d{1,9}", q):  # "#42": that job
        cond.append(Job.id == int(q[1:]))
    elif q:
        pattern = _like(q)
        text = or_(
            func.lower(Job.name).like(pattern, escape="\\"),
            func.lower(Job.kind).like(pattern, escape="\\"),
            func.lower(cast(Job.config, String)).like(pattern, escape="\\"),
        )
        cond.append(or_(Job.id == int(q), text) if q.isdigit() and len(q) < 10 else text)
    # counts per state of the other filters, so the state chips say what each would show
    counts = dict(s.execute(select(Job.state, func.count()).where(*cond).group_by(Job.state)).all())
    if state is not None:
        cond.append(Job.state == state)
    total = s.scalar(select(func.count(Job.id)).where(*cond)) or 0
    rows = s.execute(
        select(Job, MOTION)
        .options(defer(Job.config))
        .where(*cond)
        .order_by(Job.id.desc())
        .limit(limit)
        .offset(offset)
    ).all()
    kinds = sorted(s.scalars(select(Job.kind).distinct()))
    items = []
    for job, motion in rows:
        out = job_out(job, JobSummary)
        fields = {k: out[k] for k in JobRow.model_fields if k in out}
        items.append(JobRow(**fields, motion=motion_name(motion)))
    return JobTable(items=items, total=total, counts=counts, kinds=kinds)


@router.get("/jobs/{job_id}/metrics/cursor")
def metric_cursor(job_id: RowId, s: DbSession) -> MetricCursor:
    """Where a chart that has just read the series starts following the live stream
    (`?after=last_id`): read this first, then the series, so no point falls in between."""
    job_or_404(s, job_id)
    return MetricCursor(
        last_id=s.scalar(select(func.max(Metric.id)).where(Metric.job_id == job_id)) or 0
    )


EVAL_NAME = r"^[A-Za-z0-9_.-]{1,200}$"
MAX_RECORD_BYTES = 8 * 1024 * 1024


@router.get(
    "/jobs/{job_id}/evals/{name}",
    responses={404: {"description": "no such record"}, 413: {"description": "too large"}},
)
def job_eval_record(
    job_id: RowId,
    name: Annotated[str, PathParam(pattern=EVAL_NAME)],
    s: DbSession,
    settings: AppSettings,
) -> dict[str, Any]:
    """One evaluation record as the run wrote it (a report draws its tables, histograms and
    curves from it)."""
    path = RunDir(settings.run_dir(job_or_404(s, job_id))).eval_file(name)
    if not path.is_file():
        raise HTTPException(404, f"job {job_id} has no evaluation record {name!r}")
    if path.stat().st_size > MAX_RECORD_BYTES:
        raise HTTPException(413, f"record {name!r} is over {MAX_RECORD_BYTES} bytes")
    try:
        return json.loads(path.read_text())
    except ValueError as e:
        raise HTTPException(422, f"record {name!r} is not JSON: {e}") from None


@router.get("/jobs/{job_id}/evals")
def job_evals(job_id: RowId, s: DbSession, settings: AppSettings) -> list[EvalRecord]:
    """The run's evaluation records (eval/<name>.json: mean of return, length, DTW cost, pose
    error...) in training order, where this API shares the workers' disk (as for the log)."""
    folder = RunDir(settings.run_dir(job_or_404(s, job_id))).evals
    out = []
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            continue  # being written (the runner replaces it atomically) or foreign
        if not isinstance(record, dict):
            continue
        summary = {
            k: float(v["mean"])
            for k, v in record.items()
            if isinstance(v, dict) and isinstance(v.get("mean"), int | float)
        }
        out.append(
            EvalRecord(
                name=path.stem,
                iteration=_int(record.get("iteration")),
                samples=_int(record.get("samples")),
                summary=summary,
            )
        )
    return sorted(out, key=lambda r: (r.iteration is None, r.iteration or 0, r.name))
