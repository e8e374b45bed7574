"""Sweeps: submit (every point of the space validated by the job kind's schema), list,
detail (trials, best, parameter importances), cancel, group curves; and the group curve of
any jobs named together."""

import json
from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Query
from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db import Database
from backend.deps import AppSettings, DbSession, Queue, get_db
from backend.groups import Axis, NoAxis, Stat, band, job_curves
from backend.models import Job, Sweep, SweepTrial
from backend.routes.jobs import (
    check_config_size,
    check_experiment,
    validated_config,
    validation_detail,
)
from backend.schemas import (
    GroupCurve,
    RowId,
    SweepDetail,
    SweepOut,
    SweepSubmit,
    SweepTrialOut,
)
from backend.sweeps import advance, cancel_sweep, publish, record_of, trials_of
from mimic.jobs import job_kinds
from mimic.sweeps.planner import best_trial, importances
from mimic.sweeps.spec import SweepSpec, check_points

router = APIRouter(tags=["sweeps"])
MAX_GROUP_JOBS = 200
Metric = Annotated[str, Query(min_length=1, max_length=200)]


def _validated_base(s: Session, settings, body: SweepSubmit) -> dict[str, Any]:
    """The base config resolved and validated as a job's would be; its errors located
    under body.base."""
    check_config_size(settings, body.base.config, "base")
    try:
        return validated_config(s, settings, body.base.kind, body.base.config)
    except HTTPException as e:
        for err in e.detail:
            err["loc"] = ["body", "base", *err["loc"][1:]]
        raise


def _trial_out(t: SweepTrial, job_state: str | None) -> SweepTrialOut:
    steps = [int(k) for k in (t.intermediate or {})]
    return SweepTrialOut(
        number=t.number,
        params=t.params,
        seed=t.seed,
        job_id=t.job_id,
        job_state=job_state,
        state=t.state,
        value=t.value,
        pruned_step=t.pruned_step,
        last_step=max(steps, default=None),
        error=t.error,
    )


def _job_states(s: Session, trials: list[SweepTrial]) -> dict[int, str]:
    ids = [t.job_id for t in trials if t.job_id is not None]
    return dict(s.execute(select(Job.id, Job.state).where(Job.id.in_(ids))).all()) if ids else {}


def _sweep_out(s: Session, sweep: Sweep, trials: list[SweepTrial], model=SweepOut):
    spec = SweepSpec.model_validate(sweep.spec)
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.state] = counts.get(t.state, 0) + 1
    best = best_trial(spec, [record_of(t) for t in trials])
    best_row = next((t for t in trials if best is not None and t.number == best.number), None)
    states = _job_states(s, [best_row] if best_row else [])
    fields: dict[str, Any] = {
        "id": sweep.id,
        "name": sweep.name,
        "kind": sweep.kind,
        "state": sweep.state,
        "experiment_id": sweep.experiment_id,
        "trials_total": sweep.trials_total,
        "trials": counts,
        "objective": spec.objective.model_dump(),
        "best": None if best_row is None else _trial_out(best_row, states.get(best_row.job_id)),
        "created_at": sweep.created_at,
        "finished_at": sweep.finished_at,
    }
    if model is SweepDetail:
        states = _job_states(s, trials)
        fields.update(
            spec=sweep.spec,
            base_config=sweep.base_config,
            trial_list=[_trial_out(t, states.get(t.job_id)) for t in trials],
            importances=importances(spec, [record_of(t) for t in trials]),
        )
    return model(**fields)


def sweep_or_404(s: Session, sweep_id: int) -> Sweep:
    sweep = s.get(Sweep, sweep_id)
    if sweep is None:
        raise HTTPException(404, f"no sweep {sweep_id}")
    return sweep


@router.post(
    "/sweeps",
    status_code=201,
    responses={422: {"description": "a field of the file, or a point of the space, is invalid"}},
)
def submit_sweep(
    body: SweepSubmit,
    s: DbSession,
    settings: AppSettings,
    queue: Queue,
    db: Annotated[Database, Depends(get_db)],
) -> SweepDetail:
    base = _validated_base(s, settings, body)
    spec = SweepSpec.model_validate(body.model_dump(exclude={"experiment_id"}))
    try:
        check_points(spec, job_kinds()[spec.base.kind].config_model, base)
    except ValidationError as e:
        raise HTTPException(422, validation_detail(e, ("body",))) from None
    check_experiment(s, body.experiment_id)
    sweep = Sweep(
        name=spec.name,
        kind=spec.base.kind,
        spec=spec.model_dump(mode="json"),
        base_config=base,
        experiment_id=body.experiment_id,
        state="running",
        trials_total=spec.trials,
    )
    s.add(sweep)
    s.commit()  # and no lock held: advance() writes in its own transactions
    publish(db, queue, advance(db, settings, sweep.id))
    return _sweep_out(s, sweep, trials_of(s, sweep.id), SweepDetail)


@router.get("/sweeps")
def list_sweeps(
    s: DbSession,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> list[SweepOut]:
    sweeps = s.scalars(select(Sweep).order_by(Sweep.id.desc()).limit(limit).offset(offset)).all()
    return [_sweep_out(s, sw, trials_of(s, sw.id)) for sw in sweeps]


@router.get("/sweeps/{sweep_id}")
def get_sweep(sweep_id: RowId, s: DbSession) -> SweepDetail:
    sweep = sweep_or_404(s, sweep_id)
    return _sweep_out(s, sweep, trials_of(s, sweep_id), SweepDetail)


@router.post("/sweeps/{sweep_id}/cancel", responses={409: {"description": "already ended"}})
def cancel(sweep_id: RowId, s: DbSession) -> SweepOut:
    sweep = sweep_or_404(s, sweep_id)
    if sweep.state != "running":
        raise HTTPException(409, f"sweep {sweep_id} is already {sweep.state}")
    cancel_sweep(s, sweep)
    s.flush()
    s.refresh(sweep)
    return _sweep_out(s, sweep, trials_of(s, sweep_id))


@router.get("/sweeps/{sweep_id}/groups")
def sweep_groups(
    sweep_id: RowId,
    s: DbSession,
    metric: Annotated[str | None, Query(max_length=200)] = None,
    x: Axis = "step",
    stat: Stat = "mean",
    points: Annotated[int, Query(ge=2, le=2000)] = 200,
) -> list[GroupCurve]:
    """One curve per point of the space: its trials (one per seed) as mean or IQM with a
    bootstrap 95 % band; `metric` defaults to the objective's."""
    sweep = sweep_or_404(s, sweep_id)
    metric = metric or sweep.spec["objective"]["metric"]
    groups: dict[str, list[SweepTrial]] = {}
    for t in trials_of(s, sweep_id):
        if t.job_id is not None:
            groups.setdefault(json.dumps(t.params, sort_keys=True), []).append(t)
    out = []
    for members in groups.values():
        job_ids = [t.job_id for t in members]
        b = band(curves(s, job_ids, metric, x, points), stat, points)
        label = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in members[0].params.items())  # fmt: skip
        out.append(
            GroupCurve(
                label=label,
                params=members[0].params,
                job_ids=job_ids,
                runs=b.runs,
                x=b.x,
                center=b.center,
                low=b.low,
                high=b.high,
            )  # fmt: skip
        )
    return out


def curves(s: DbSession, job_ids: list[int], metric: str, x: Axis, points: int):
    try:
        return job_curves(s, job_ids, metric, x, points)
    except NoAxis as e:
        raise HTTPException(422, [{"loc": ["query", "x"], "msg": str(e)}]) from None


@router.get("/groups/curve")
def group_curve(
    s: DbSession,
    job_ids: Annotated[str, Query(min_length=1, max_length=4000, description="ids, commas")],
    metric: Metric,
    x: Axis = "step",
    stat: Stat = "mean",
    points: Annotated[int, Query(ge=2, le=2000)] = 200,
) -> GroupCurve:
    """Any jobs drawn as one group (the seeds of a config run by hand, say)."""
    try:
        ids = [int(i) for i in job_ids.split(",") if i.strip()]
    except ValueError:
        msg = f"expected job ids separated by commas; got {job_ids[:80]!r}"
        raise HTTPException(422, [{"loc": ["query", "job_ids"], "msg": msg}]) from None
    if not ids or len(ids) > MAX_GROUP_JOBS:
        msg = f"name 1 to {MAX_GROUP_JOBS} jobs; got {len(ids)}"
        raise HTTPException(422, [{"loc": ["query", "job_ids"], "msg": msg}])
    found = set(s.scalars(select(Job.id).where(Job.id.in_(ids))))
    if missing := [i for i in ids if i not in found]:
        raise HTTPException(422, [{"loc": ["query", "job_ids"], "msg": f"no jobs {missing}"}])
    b = band(curves(s, ids, metric, x, points), stat, points)
    return GroupCurve(label=f"{len(ids)} jobs", job_ids=ids, runs=b.runs, x=b.x,
                      center=b.center, low=b.low, high=b.high)  # fmt: skip
