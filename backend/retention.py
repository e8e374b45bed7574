"""Which checkpoints of a job the database keeps, applied by the worker's ingest each time new
ones arrive, and to every job by `mimiclab prune` (databases from before retention).

Kept: the newest `keep_last` (by step), every `keep_every`-th to arrive (seq 10, 20, ...:
snapshots spread over the run), the best by the run's own evaluation at that step (when the run
evaluates), and any that a queued or running job's config names (an evaluate job submitted
with `checkpoint:ID` or `job:ID` must still find its file). The rest are deleted, bytes and
all; the run directory on the worker's disk is the engine's business (`keep_checkpoints`).
"""

import json
import math
import re
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from backend.models import QUEUED, RUNNING, Checkpoint, Job
from backend.settings import Settings

ARTIFACT_ID = re.compile(r"/artifacts/checkpoints/([0-9a-f]{32})\.pt")


@dataclass(frozen=True)
class Row:
    id: str
    seq: int
    step: int
    eval_value: float | None


@dataclass(frozen=True)
class Retention:
    keep_last: int = 3
    keep_every: int = 10  # 0: none
    keep_best: bool = True
    best_mode: Literal["max", "min"] = "max"

    @classmethod
    def from_settings(cls, settings: Settings) -> "Retention":
        return cls(
            settings.checkpoint_keep_last,
            settings.checkpoint_keep_every,
            settings.checkpoint_keep_best,
            settings.checkpoint_best_mode,
        )

    def kept(self, rows: list[Row]) -> set[str]:
        by_step = sorted(rows, key=lambda r: r.step)
        keep = {r.id for r in by_step[-self.keep_last :]}
        if self.keep_every:
            keep |= {r.id for r in rows if r.seq % self.keep_every == 0}
        scored = [r for r in by_step if r.eval_value is not None and math.isfinite(r.eval_value)]
        if self.keep_best and scored:
            sign = 1.0 if self.best_mode == "max" else -1.0
            # ties go to the later checkpoint (trained longer for the same score)
            keep.add(max(scored, key=lambda r: (sign * r.eval_value, r.step)).id)
        return keep


def pinned_checkpoints(s: Session) -> set[str]:
    """Ids of checkpoints that a queued or running job's config names (as its artifact file)."""
    configs = s.scalars(select(Job.config).where(Job.state.in_((QUEUED, RUNNING))))
    return {m for c in configs for m in ARTIFACT_ID.findall(json.dumps(c))}


def prune(s: Session, job_id: int, retention: Retention) -> list[str]:
    """Delete the job's checkpoints the policy does not keep; their file names."""
    rows = [
        Row(*r)
        for r in s.execute(
            select(Checkpoint.id, Checkpoint.seq, Checkpoint.step, Checkpoint.eval_value).where(
                Checkpoint.job_id == job_id
            )
        )
    ]
    keep = retention.kept(rows) | pinned_checkpoints(s)
    doomed = [r.id for r in rows if r.id not in keep]
    if not doomed:
        return []
    names = list(s.scalars(select(Checkpoint.filename).where(Checkpoint.id.in_(doomed))))
    s.execute(delete(Checkpoint).where(Checkpoint.id.in_(doomed)))
    return names


def prune_all(s: Session, retention: Retention) -> tuple[int, int]:
    """Apply the policy to every job: (checkpoints deleted, bytes freed)."""
    jobs = list(s.scalars(select(Checkpoint.job_id).distinct()))
    before = s.execute(select(func.count(Checkpoint.id), func.sum(Checkpoint.size))).one()
    for job_id in jobs:
        prune(s, job_id, retention)
    after = s.execute(select(func.count(Checkpoint.id), func.sum(Checkpoint.size))).one()
    return before[0] - after[0], int((before[1] or 0) - (after[1] or 0))


def eval_value(record: dict, key: str) -> float | None:
    """`key` ("return.mean") of an evaluation record; None when absent or not a number."""
    value: object = record
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None
