"""References to stored artifacts inside a job's config, turned into files a run can open.

    "upload:NAME"     an uploaded motion clip
    "checkpoint:ID"   a stored checkpoint (its opaque id)
    "job:ID"          the newest checkpoint of job ID
    "policy:NAME"     a shipped policy: policies/NAME.pt of the repository (GET /api/policies)

At submit the API writes the artifact to $MIMICLAB_HOME/artifacts/<kind>/<id><suffix> and puts
that path in the config, so the engine's validators see a real file. A worker on another host
(another disk) writes any such file it lacks from the database before the run starts.

Unless the settings allow it (embedded mode, single-user), a submitted config may not name
files of the server itself: the engine's CLI accepts paths, but over a shared API they would let
any token holder read files of the server through the job runner. That includes a bare name
("secret.txt"): the engine would open it relative to the worker's working directory.
"""

import os
import re
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.models import Checkpoint, Job, MotionUpload
from mimic.atomic import write_atomic

REFERENCE = re.compile(r"^(upload|checkpoint|job|policy):(.+)$")
ARTIFACT = re.compile(r"/artifacts/(motions|checkpoints)/([0-9a-f]{32})\.(txt|pt)$")
POLICIES_DIR = Path(os.environ.get("MIMICLAB_POLICIES", Path(__file__).parents[1] / "policies"))
POLICY_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
# file names a run would open: refused as server paths even where no such file is here
FILE_SUFFIXES = (".txt", ".json", ".pt", ".npz", ".yaml", ".yml")


def shipped_policies() -> dict[str, Path]:
    """Name -> policies/NAME.pt, for every shipped policy file."""
    if not POLICIES_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(POLICIES_DIR.glob("*.pt")) if POLICY_NAME.fullmatch(p.stem)}


class UnknownReference(ValueError):
    def __init__(self, loc: list, msg: str):
        super().__init__(msg)
        self.loc, self.msg = loc, msg


def _write(path: Path, data: bytes) -> None:
    if path.exists():
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, data)


def _resolve_one(s: Session, home: Path, loc: list, kind: str, key: str) -> str:
    if kind == "policy":
        shipped = shipped_policies()
        if key not in shipped:
            names = ", ".join(shipped) or "none"
            raise UnknownReference(loc, f"no shipped policy {key!r}; shipped: {names}")
        return str(shipped[key].resolve())
    if kind == "upload":
        upload = s.scalar(select(MotionUpload).where(MotionUpload.name == key))
        if upload is None:
            raise UnknownReference(loc, f"no uploaded motion named {key!r}")
        path = home / "artifacts" / "motions" / f"{upload.id}.txt"
        _write(path, upload.text.encode())
        return str(path)
    if kind == "job":
        if not key.isdigit():
            raise UnknownReference(loc, f"job:{key}: expected a job id")
        ckpt = s.scalar(
            select(Checkpoint)
            .where(Checkpoint.job_id == int(key))
            .order_by(Checkpoint.step.desc())
            .limit(1)
        )
        if ckpt is None:
            raise UnknownReference(loc, f"job {key} has no checkpoint")
    else:
        ckpt = s.get(Checkpoint, key) if re.fullmatch(r"[0-9a-f]{32}", key) else None
        if ckpt is None:
            raise UnknownReference(loc, f"no checkpoint {key!r}")
    path = home / "artifacts" / "checkpoints" / f"{ckpt.id}.pt"
    _write(path, ckpt.data)
    return str(path)


def resolve(
    s: Session, home: Path, config: Any, loc: list | None = None, allow_paths: bool = False
) -> Any:
    """The config with every reference replaced by its file's path."""
    loc = loc or []
    if isinstance(config, dict):
        return {k: resolve(s, home, v, [*loc, k], allow_paths) for k, v in config.items()}
    if isinstance(config, list):
        return [resolve(s, home, v, [*loc, i], allow_paths) for i, v in enumerate(config)]
    if isinstance(config, str) and (m := REFERENCE.match(config)):
        return _resolve_one(s, home, loc, m.group(1), m.group(2))
    if isinstance(config, str) and not allow_paths and _is_server_path(config, home):
        raise UnknownReference(
            loc,
            f"{config[:200]!r} is a server file path; name a shipped motion, upload:NAME, "
            "checkpoint:ID, job:ID or policy:NAME instead",
        )
    return config


def _is_server_path(value: str, home: Path) -> bool:
    """Absolute, home-relative or parent-escaping paths, names of existing files or folders
    (relative ones too: a worker opens those in its working directory), and file names with a
    clip, checkpoint or data suffix even where nothing of that name is here. An env id
    ("mimic/HumanoidImitate-v0") or a shipped clip name ("walk") is none of these. Allowed: the
    artifact files and shipped policies a resolved config names (a clone's or retry's source).
    A value the file system cannot even look up (too long) is refused as a path."""
    try:
        if ARTIFACT.search(value):
            if Path(value).resolve().parent.parent == (home / "artifacts").resolve():
                return False
        if value.endswith(".pt") and Path(value).resolve().parent == POLICIES_DIR.resolve():
            return False
        if value.startswith(("/", "~", "\\")) or ".." in value.replace("\\", "/").split("/"):
            return True
        return value.lower().endswith(FILE_SUFFIXES) or (value != "" and Path(value).exists())
    except (OSError, ValueError):  # ENAMETOOLONG, an embedded NUL byte
        return True


def materialize(s: Session, config: Any) -> None:
    """Write every artifact file the config names that this host lacks."""
    if isinstance(config, dict):
        for v in config.values():
            materialize(s, v)
    elif isinstance(config, list):
        for v in config:
            materialize(s, v)
    elif isinstance(config, str) and (m := ARTIFACT.search(config)):
        path = Path(config)
        if path.exists():
            return
        if m.group(1) == "motions":
            upload = s.get(MotionUpload, m.group(2))
            if upload is not None:
                _write(path, upload.text.encode())
        else:
            ckpt = s.get(Checkpoint, m.group(2))
            if ckpt is not None:
                _write(path, ckpt.data)


# -- inputs of the offline stages (mimic/offline/config.py STAGE_INPUTS) ----------


def _band(value: Any) -> tuple[float, float] | None:
    ok = isinstance(value, list | tuple) and len(value) == 2
    if ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return float(value[0]), float(value[1])
    return None  # absent or malformed: the config model reports a malformed one


def resolve_stage_inputs(s: Session, home: Path, kind: str, config: Any) -> Any:
    """An offline stage's `job:ID` inputs: the job must exist and be of the kind the field
    needs; a dataset's `behaviour: job:ID` becomes the train job's checkpoint files inside
    `iterations` (none there is refused: an empty band); other inputs need a succeeded job
    (its output is written last). Other kinds and fields pass through to `resolve`."""
    from mimic.offline.config import STAGE_INPUTS

    inputs = STAGE_INPUTS.get(kind)
    if not inputs or not isinstance(config, dict):
        return config
    out = dict(config)
    for field, needed in inputs.items():
        value = config.get(field)
        if isinstance(value, list):  # behaviour's list form: each reference of the kind needed
            for i, item in enumerate(value):
                _check_source_kind(s, [field, i], item, needed)
            continue
        m = re.fullmatch(r"job:(\d+)", value) if isinstance(value, str) else None
        if m is None:
            continue
        job = _job_of_kind(s, [field], int(m.group(1)), needed)
        if field != "behaviour":
            if job.state != "succeeded":
                raise UnknownReference(
                    [field], f"job {job.id} is {job.state}; its output exists once it succeeded"
                )
            continue
        band = _band(config.get("iterations"))
        rows = s.scalars(
            select(Checkpoint).where(Checkpoint.job_id == job.id).order_by(Checkpoint.step)
        ).all()
        chosen = [c for c in rows if band is None or band[0] <= c.step <= band[1]]
        if not chosen:
            steps = ", ".join(str(c.step) for c in rows) or "none"
            where = ["iterations"] if band and rows else [field]
            raise UnknownReference(
                where, f"no checkpoint of job {job.id} in the band {band}; its steps: {steps}"
            )
        paths = []
        for c in chosen:
            path = home / "artifacts" / "checkpoints" / f"{c.id}.pt"
            _write(path, c.data)
            paths.append(str(path))
        out[field] = paths
    return out


def _job_of_kind(s: Session, loc: list, job_id: int, needed: str) -> Job:
    job = s.get(Job, job_id)
    if job is None:
        raise UnknownReference(loc, f"no job {job_id}")
    if job.kind != needed:
        field = ".".join(str(p) for p in loc)
        raise UnknownReference(
            loc, f"job {job.id} is a {job.kind!r} job; {field} needs a {needed!r} job"
        )
    return job


def _check_source_kind(s: Session, loc: list, value: Any, needed: str) -> None:
    """A `job:ID` or `checkpoint:ID` in a list of inputs must be of a job of kind `needed`."""
    m = REFERENCE.match(value) if isinstance(value, str) else None
    if m is None or m.group(1) not in ("job", "checkpoint"):
        return  # a path or a policy: the config model and `resolve` judge it
    if m.group(1) == "job":
        if m.group(2).isdigit():  # (otherwise `resolve` names the malformed id)
            _job_of_kind(s, loc, int(m.group(2)), needed)
        return
    owner = s.scalar(select(Checkpoint.job_id).where(Checkpoint.id == m.group(2)))
    if owner is not None:  # (an unknown checkpoint: `resolve` names it)
        _job_of_kind(s, loc, owner, needed)
