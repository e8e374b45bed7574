"""Shipped policies: the trained controllers in the repository's policies/ folder.

Each is policies/NAME.pt (mimic/learn/policy.py writes it; torch) with a JSON sidecar
policies/NAME.json beside it that says what the file holds without loading it: the API stays
free of torch. A config names one as `policy:NAME` (backend/references.py), e.g. the `source` of
an `evaluate` job.
"""

import json
from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel, Field

from backend.references import shipped_policies

router = APIRouter(tags=["policies"])

POLICY_FORMAT = "mimiclab-policy"
MAX_SIDECAR_BYTES = 1 << 20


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
    return PolicyOut(**out, env_id=env["id"], metadata=doc)


@router.get("/policies")
def list_policies() -> list[PolicyOut]:
    return [
        read_sidecar(name, path.stat().st_size, path.with_suffix(".json"))
        for name, path in shipped_policies().items()
    ]
