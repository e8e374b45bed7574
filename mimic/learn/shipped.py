"""Shipped policies: a trained policy as a small file, with a JSON sidecar readable without torch.

`export_policy(source, out)` writes, from a training run directory or checkpoint:

* OUT.pt — the policy network and its observation normaliser only (no optimiser, no value
  function, no env states): {"format": "mimiclab-policy", "version": 1, "spec": the
  PolicySpec fields, "config": the run's TrainConfig as JSON text, "state_dict": tensors},
  loadable with torch.load(weights_only=True) and by mimic.learn.policy.load_policy;
* OUT.json — what the service lists (GET /api/policies) without importing torch:
  {"format", "version", "name", "env": {"id", "kwargs", "action_scaling"}, "obs_dim",
  "act_dim", "policy": the policy config, "seed", "iterations", "samples", "wall_time_s",
  "source", "file_bytes", "sha256", "lineage", "samples_total", "wall_time_total_s",
  "evaluation": {"episodes", "seed", "return", "length", "terminated", "pose_error",
  "dtw_cost": {mean, std, min, max}} or null, "config"}.

`reevaluate(FILE.pt)` replaces a sidecar's evaluation with a fresh one of this build.

`lineage` lists the policies a warm-started run began from, oldest first, each with its
source, samples and wall-clock (and sha256 for a shipped file); `samples_total` and
`wall_time_total_s` add theirs to the run's own.
"""

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import torch

from mimic.atomic import save_atomic, write_atomic
from mimic.learn.checkpoint import CheckpointError, load_checkpoint
from mimic.learn.evaluate import evaluate_policy
from mimic.learn.policy import (
    POLICY_FORMAT,
    POLICY_VERSION,
    load_policy,
    policy_of_checkpoint,
    resolve_source,
)


def provenance(path: Path) -> dict[str, Any]:
    """What a training checkpoint or a shipped policy file (with its sidecar) records of its
    training: source, and where recorded iterations, samples, wall_time_s (a shipped file
    also its sha256); `lineage`, the policies its run began from."""
    try:
        state = load_checkpoint(path)
    except CheckpointError:  # a shipped policy file
        me = {"source": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
        sidecar = path.with_suffix(".json")
        doc = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
        me.update({k: doc[k] for k in ("iterations", "samples", "wall_time_s") if k in doc})
        return {**me, "lineage": doc.get("lineage", [])}
    me: dict[str, Any] = {"source": str(path)}
    if "iteration" in state:
        me["iterations"] = int(state["iteration"]) + 1
    if "samples" in state:
        me["samples"] = int(state["samples"])
    if "wall_time" in state:
        me["wall_time_s"] = round(float(state["wall_time"]), 1)
    return {**me, "lineage": state.get("lineage", [])}


def lineage_of(path: Path) -> list[dict[str, Any]]:
    """The lineage of a run that warm-starts from `path`: that policy's own lineage, then the
    policy itself."""
    me = provenance(path)
    return [*me.pop("lineage"), me]


def export_policy(
    source: str | os.PathLike,
    out: str | os.PathLike,
    eval_episodes: int = 16,
    eval_seed: int = 12345,
) -> dict[str, Any]:
    """Write OUT (.pt) and its .json sidecar; returns the sidecar. `eval_episodes`
    deterministic episodes of the env's own settings go into it (0: none)."""
    out = Path(out)
    if out.suffix != ".pt":
        raise ValueError(f"{out}: a shipped policy file is named NAME.pt")
    path = resolve_source(source)
    state = load_checkpoint(path)
    cfg, spec, weights = policy_of_checkpoint(state, path)
    doc = {
        "format": POLICY_FORMAT,
        "version": POLICY_VERSION,
        "spec": spec.to_dict(),
        "config": json.dumps(cfg.model_dump(mode="json")),
        "state_dict": {k: v.detach().cpu().clone() for k, v in weights.items()},
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    save_atomic(out, lambda tmp: torch.save(doc, tmp))
    evaluation = evaluate_file(out, eval_episodes, eval_seed) if eval_episodes else None
    raw = out.read_bytes()
    lineage = state.get("lineage", [])
    policy_cfg = cfg.policy.model_dump(mode="json")
    sidecar = {
        "format": POLICY_FORMAT,
        "version": POLICY_VERSION,
        "name": out.stem,
        "env": cfg.env.model_dump(mode="json"),
        "obs_dim": spec.obs_dim,
        "act_dim": spec.act_dim,
        "policy": policy_cfg,
        "seed": cfg.seed,
        "iterations": int(state["iteration"]) + 1,
        "samples": int(state["samples"]),
        "wall_time_s": round(float(state["wall_time"]), 1),
        "source": str(path),
        "file_bytes": len(raw),
        "sha256": hashlib.sha256(raw).hexdigest(),
        "lineage": lineage,
        "samples_total": int(state["samples"]) + sum(a.get("samples", 0) for a in lineage),
        "wall_time_total_s": round(
            float(state["wall_time"]) + sum(a.get("wall_time_s", 0.0) for a in lineage), 1
        ),
        "evaluation": evaluation,
        "config": cfg.model_dump(mode="json"),
    }
    write_atomic(out.with_suffix(".json"), json.dumps(sidecar, indent=2) + "\n")
    return sidecar


def evaluate_file(path: Path, episodes: int, seed: int) -> dict[str, Any]:
    """The sidecar's `evaluation` of a policy file: `episodes` deterministic episodes from
    `seed`, on the env settings the policy was trained with (as a user of the file gets)."""
    cfg, policy, _ = load_policy(path)
    record = evaluate_policy(
        policy, cfg.env.id, cfg.env.kwargs.for_evaluation(), episodes, seed,
        scaling=cfg.env.action_scaling,
    )  # fmt: skip
    return {
        "episodes": episodes,
        "seed": seed,
        **{k: v for k, v in record.items() if isinstance(v, dict)},
    }


def reevaluate(path: str | os.PathLike, episodes: int = 16, seed: int = 12345) -> dict[str, Any]:
    """Replace the `evaluation` of a shipped policy's sidecar with a fresh one (this build's
    metrics, e.g. success rate and MPJPE for a file evaluated before they existed); the rest
    of the sidecar stays. Refuses a sidecar that does not describe this file (sha256)."""
    path = Path(path)
    sidecar_path = path.with_suffix(".json")
    if not sidecar_path.is_file():
        raise FileNotFoundError(f"{path}: no sidecar {sidecar_path.name} beside it")
    sidecar = json.loads(sidecar_path.read_text())
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if sidecar.get("sha256") != digest:
        raise CheckpointError(
            f"{sidecar_path}: its sha256 {str(sidecar.get('sha256'))[:12]}... is not that of "
            f"{path.name} ({digest[:12]}...): the sidecar belongs to another file"
        )
    sidecar["evaluation"] = evaluate_file(path, episodes, seed)
    write_atomic(sidecar_path, json.dumps(sidecar, indent=2) + "\n")
    return sidecar
