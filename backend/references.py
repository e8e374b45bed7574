"""References to stored artifacts inside a job's config, turned into files a run can open.

    "upload:NAME"     an uploaded motion clip
    "checkpoint:ID"   a stored checkpoint (its opaque id)
    "job:ID"          the newest checkpoint of job ID
    "policy:NAME"     a shipped policy: policies/NAME.pt of the repository (GET /api/policies)

Only the fields the engine types as references are read (mimic/references.py: a motion, a
policy, an earlier job's output); a string of the same shape in any other field is the
config model's to judge. At submit the API writes the artifact to
$MIMICLAB_HOME/artifacts/<kind>/<id><suffix> and puts that path in the config, so the engine's
validators see a real file. A worker on another host (another disk) writes any such file it
lacks from the database before the run starts.

A field typed `JobOutput(kind=K)` must name, by `job:ID` (or `checkpoint:ID` in a list), a job
of kind K: its output once it succeeded, or, where the marker says `checkpoints_within=BAND`,
the job's checkpoint files whose steps lie in the sibling field BAND (none there is refused).

Unless the settings allow it (embedded mode, single-user), a submitted config may not name
files of the server itself in those fields: the engine's CLI accepts paths, but over a shared
API they would let any token holder read files of the server through the job runner. That
includes a bare name ("secret.txt"): the engine would open it relative to the worker's working
directory. (No other field of a config names a file: the rest are numbers, flags, allow-listed
env ids, body names and run-directory file names without a folder.)
"""

import copy
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.models import Checkpoint, Job, MotionUpload
from mimic.atomic import write_atomic
from mimic.jobs import get_kind
from mimic.references import JobOutput, Location, Reference, reference_fields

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


def _job_id(key: str) -> int | None:
    return int(key) if key.isascii() and key.isdigit() else None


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
        job_id = _job_id(key)
        if job_id is None:
            raise UnknownReference(loc, f"job:{key}: expected a job id")
        ckpt = s.scalar(
            select(Checkpoint)
            .where(Checkpoint.job_id == job_id)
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


def resolve(s: Session, home: Path, config: Any, kind: str, *, allow_paths: bool = False) -> Any:
    """The config of a job of kind `kind` with every reference in its reference-typed fields
    replaced by its file's path (and the artifact written there); the inputs of earlier jobs
    (`JobOutput` fields) are checked first. Raises UnknownReference at the field for a
    reference to nothing, an input of a job of the wrong kind or state, and (unless
    `allow_paths`) a path of a server file. Other fields are left as they are."""
    found = list(_reference_fields(kind, config))
    out = copy.deepcopy(config)
    done: set[Location] = set()
    for loc, value, ref in found:
        if isinstance(ref, JobOutput):
            paths = _job_output(s, home, config, loc, value, ref)
            if paths is not None:
                _put(out, loc, paths)
                done.add(loc)
    for loc, value, _ref in found:
        if loc in done:
            continue
        if m := REFERENCE.match(value):
            _put(out, loc, _resolve_one(s, home, list(loc), m.group(1), m.group(2)))
        elif not allow_paths and _is_server_path(value, home):
            raise UnknownReference(
                list(loc),
                f"{value[:200]!r} is a server file path; name a shipped motion, upload:NAME, "
                "checkpoint:ID, job:ID or policy:NAME instead",
            )
    return out


def _reference_fields(kind: str, config: Any) -> Iterator[tuple[Location, str, Reference]]:
    """The reference-typed strings of the config (mimic/references.py)."""
    for loc, value, ref in reference_fields(get_kind(kind).config_model, config):
        if isinstance(value, str):
            yield loc, value, ref


def _get(config: Any, loc: Location) -> Any:
    for part in loc:
        if isinstance(config, dict) and isinstance(part, str):
            config = config.get(part)
        elif isinstance(config, list) and isinstance(part, int) and part < len(config):
            config = config[part]
        else:
            return None
    return config


def _put(config: Any, loc: Location, value: Any) -> None:
    _get(config, loc[:-1])[loc[-1]] = value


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


# -- inputs that are earlier jobs' outputs (mimic/references.py JobOutput) -------------


def _band(value: Any) -> tuple[float, float] | None:
    ok = isinstance(value, list | tuple) and len(value) == 2
    if ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return float(value[0]), float(value[1])
    return None  # absent or malformed: the config model reports a malformed one


def _job_output(
    s: Session, home: Path, config: Any, loc: Location, value: str, ref: JobOutput
) -> list[str] | None:
    """Check an input that names an earlier job: it must exist and be of kind `ref.kind`.
    A `job:ID` of the field itself needs a succeeded job (its output is written last), or,
    with `ref.checkpoints_within`, becomes the paths of the job's checkpoint files inside that
    sibling band (returned; none there is refused: an empty band). In a list of inputs each
    `job:ID` or `checkpoint:ID` must be of a job of that kind. Anything else, and the
    resolving of what is not returned, is `resolve`'s."""
    m = REFERENCE.match(value)
    if m is None:
        return None  # a path: `resolve` and the config model judge it
    scheme, key = m.groups()
    if isinstance(loc[-1], int):  # an item of a list of inputs
        if scheme == "job" and (job_id := _job_id(key)) is not None:
            _job_of_kind(s, list(loc), job_id, ref.kind)  # (a malformed id: `resolve` names it)
        elif scheme == "checkpoint":
            owner = s.scalar(select(Checkpoint.job_id).where(Checkpoint.id == key))
            if owner is not None:  # (an unknown checkpoint: `resolve` names it)
                _job_of_kind(s, list(loc), owner, ref.kind)
        return None
    job_id = _job_id(key) if scheme == "job" else None
    if job_id is None:
        return None
    job = _job_of_kind(s, list(loc), job_id, ref.kind)
    if ref.checkpoints_within is None:
        if job.state != "succeeded":
            raise UnknownReference(
                list(loc), f"job {job.id} is {job.state}; its output exists once it succeeded"
            )
        return None
    band_loc = (*loc[:-1], ref.checkpoints_within)
    band = _band(_get(config, band_loc))
    rows = s.scalars(
        select(Checkpoint).where(Checkpoint.job_id == job.id).order_by(Checkpoint.step)
    ).all()
    chosen = [c for c in rows if band is None or band[0] <= c.step <= band[1]]
    if not chosen:
        steps = ", ".join(str(c.step) for c in rows) or "none"
        where = band_loc if band and rows else loc
        raise UnknownReference(
            list(where), f"no checkpoint of job {job.id} in the band {band}; its steps: {steps}"
        )
    paths = []
    for c in chosen:
        path = home / "artifacts" / "checkpoints" / f"{c.id}.pt"
        _write(path, c.data)
        paths.append(str(path))
    return paths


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
