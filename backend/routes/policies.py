"""Shipped policies: the trained controllers in the repository's policies/ folder.

Each is policies/NAME.pt (mimic/learn/policy.py writes it; torch) with a JSON sidecar
policies/NAME.json beside it that says what the file holds without loading it: the API stays
free of torch. A config names one as `policy:NAME` (backend/references.py), e.g. the `source` of
an `evaluate` job. The list gives each policy's headline figures, read off the sidecar's
evaluation (episodes, falls, success rate, MPJPE, pose error, DTW cost), and the newest clip a
`play` job made of it, if any (the dashboard's Policies page).
"""

import json
from typing import Any

from fastapi import APIRouter
from sqlalchemy import select

from backend.deps import DbSession
from backend.models import SUCCEEDED, Clip, Job
from backend.references import shipped_policies
from backend.routes.artifacts import clip_out
from backend.schemas import ClipOut, PolicyFigures, PolicyOut

router = APIRouter(tags=["policies"])

POLICY_FORMAT = "mimiclab-policy"
MAX_SIDECAR_BYTES = 1 << 20
PLAY_JOBS_SEARCHED = 500  # the newest succeeded play jobs looked through for clips


def _mean(evaluation: dict, key: str) -> float | None:
    value = evaluation.get(key)
    mean = value.get("mean") if isinstance(value, dict) else None
    return float(mean) if isinstance(mean, int | float) else None


def figures_of(doc: dict[str, Any]) -> PolicyFigures:
    ev = doc.get("evaluation")
    if not isinstance(ev, dict):
        return PolicyFigures()
    episodes = ev.get("episodes") if isinstance(ev.get("episodes"), int) else None
    ended = _mean(ev, "terminated")  # the share of episodes that ended before the horizon
    return PolicyFigures(
        episodes=episodes,
        falls=round(ended * episodes) if ended is not None and episodes is not None else None,
        success_rate=_mean(ev, "success"),
        mpjpe_mm=_mean(ev, "mpjpe_mm"),
        pose_error=_mean(ev, "pose_error"),
        dtw_cost=_mean(ev, "dtw_cost"),
        episode_length=_mean(ev, "length"),
    )


def read_sidecar(name: str, pt_size: int, sidecar) -> PolicyOut:
    out = {"name": name, "reference": f"policy:{name}", "size_bytes": pt_size}
    if not sidecar.is_file():
        return PolicyOut(**out, env_id=None, metadata=None, problem=f"no {sidecar.name}")
    try:
        if sidecar.stat().st_size > MAX_SIDECAR_BYTES:
            raise ValueError(f"larger than {MAX_SIDECAR_BYTES} bytes")
        doc = json.loads(sidecar.read_text())
        if not isinstance(doc, dict) or doc.get("format") != POLICY_FORMAT:
            raise ValueError(f"not a {POLICY_FORMAT!r} document")
        env = doc.get("env")
        if not isinstance(env, dict) or not isinstance(env.get("id"), str):
            raise ValueError("no env.id")
    except (OSError, ValueError) as e:  # JSONDecodeError is a ValueError
        problem = f"{sidecar.name}: {e}"
        return PolicyOut(**out, env_id=None, metadata=None, problem=problem)
    return PolicyOut(**out, env_id=env["id"], metadata=doc, figures=figures_of(doc))


def newest_clips(s, paths: dict[str, str]) -> dict[str, ClipOut]:
    """Per policy name, the newest clip of the newest succeeded play job whose (resolved)
    source is that policy's file."""
    by_path = {path: name for name, path in paths.items()}
    jobs = s.execute(
        select(Job.id, Job.config)
        .where(Job.kind == "play", Job.state == SUCCEEDED)
        .order_by(Job.id.desc())
        .limit(PLAY_JOBS_SEARCHED)
    ).all()
    owner = {}
    for job_id, config in jobs:
        name = by_path.get((config or {}).get("source"))
        if name is not None:
            owner[job_id] = name
    if not owner:
        return {}
    rows = s.execute(
        select(Clip, Clip.poster.is_not(None))
        .where(Clip.job_id.in_(list(owner)))
        .order_by(Clip.job_id.desc(), Clip.created_at.desc())
    ).all()
    out: dict[str, ClipOut] = {}
    for clip, has_poster in rows:
        out.setdefault(owner[clip.job_id], clip_out(clip, has_poster))
    return out


@router.get("/policies")
def list_policies(s: DbSession) -> list[PolicyOut]:
    shipped = shipped_policies()
    listed = [
        read_sidecar(name, path.stat().st_size, path.with_suffix(".json"))
        for name, path in shipped.items()
    ]
    clips = newest_clips(s, {name: str(path.resolve()) for name, path in shipped.items()})
    for p in listed:
        p.clip = clips.get(p.name)
    return listed
