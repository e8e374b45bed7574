"""Experiments: named groups of jobs with tags and notes."""

from fastapi import APIRouter, HTTPException
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from backend.deps import DbSession
from backend.models import Experiment, Job
from backend.schemas import ExperimentIn, ExperimentOut, ExperimentPatch, RowId

router = APIRouter(tags=["experiments"])


def experiment_out(s: Session, e: Experiment) -> ExperimentOut:
    counts = s.execute(
        select(Job.state, func.count()).where(Job.experiment_id == e.id).group_by(Job.state)
    ).all()
    return ExperimentOut(
        id=e.id,
        name=e.name,
        tags=e.tags,
        notes=e.notes,
        created_at=e.created_at,
        jobs=dict(counts),
    )


def name_free(s: Session, name: str, own_id: int | None = None) -> None:
    other = s.scalar(select(Experiment.id).where(Experiment.name == name))
    if other is not None and other != own_id:
        raise HTTPException(409, f"an experiment named {name!r} exists already")


def flush_unique_name(s: Session, name: str) -> None:
    """Flush, and 409 when a concurrent request took the name since name_free looked."""
    try:
        s.flush()
    except IntegrityError:  # (the session is rolled back on the way out)
        raise HTTPException(409, f"an experiment named {name!r} exists already") from None


@router.post("/experiments", status_code=201, responses={409: {"description": "name taken"}})
def create_experiment(body: ExperimentIn, s: DbSession) -> ExperimentOut:
    name_free(s, body.name)
    e = Experiment(name=body.name, tags=body.tags, notes=body.notes)
    s.add(e)
    flush_unique_name(s, body.name)
    return experiment_out(s, e)


@router.get("/experiments")
def list_experiments(s: DbSession) -> list[ExperimentOut]:
    return [experiment_out(s, e) for e in s.scalars(select(Experiment).order_by(Experiment.id))]


def experiment_or_404(s: Session, experiment_id: int) -> Experiment:
    e = s.get(Experiment, experiment_id)
    if e is None:
        raise HTTPException(404, f"no experiment {experiment_id}")
    return e


@router.get("/experiments/{experiment_id}")
def get_experiment(experiment_id: RowId, s: DbSession) -> ExperimentOut:
    return experiment_out(s, experiment_or_404(s, experiment_id))


@router.patch("/experiments/{experiment_id}", responses={409: {"description": "name taken"}})
def update_experiment(experiment_id: RowId, body: ExperimentPatch, s: DbSession) -> ExperimentOut:
    e = experiment_or_404(s, experiment_id)
    if body.name is not None:
        name_free(s, body.name, e.id)
        e.name = body.name
    if body.tags is not None:
        e.tags = body.tags
    if body.notes is not None:
        e.notes = body.notes
    flush_unique_name(s, e.name)
    return experiment_out(s, e)
