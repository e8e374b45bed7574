"""Motion clips: the shipped ones and uploads (validated by the engine's loader), with joint
positions sampled at 30 Hz for a 3D viewer (numpy forward kinematics; no MuJoCo here)."""

import json
import math
import re
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, UploadFile
from fastapi import Path as PathParam
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from backend.deps import AppSettings, DbSession
from backend.models import MotionUpload
from backend.schemas import MotionDetail, MotionOut
from mimic.characters import forward_kinematics
from mimic.motion import Motion, MotionFormatError, load_motion, shipped_motions

router = APIRouter(tags=["motions"])
VIEWER_HZ = 30.0
VIEWER_MAX_FRAMES = 3600  # a longer clip is shown at a lower rate: the response stays bounded
# not "." or "..", and never starting with a dot: a name may end up in a file name
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}$"
MotionName = Annotated[str, PathParam(pattern=NAME_PATTERN)]


@lru_cache(maxsize=64)
def _shipped(path: Path, mtime_ns: int) -> Motion:
    return load_motion(path)


def shipped(name: str) -> Motion | None:
    path = shipped_motions().get(name)
    return None if path is None else _shipped(path, path.stat().st_mtime_ns)


class _HugeInt(str):
    """An integer of an upload that no float holds: the loader would fail on it."""


def _parse_int(text: str) -> int | _HugeInt:
    return _HugeInt(text) if math.isinf(float(text)) else int(text)


def _huge_int(doc: Any) -> str | None:
    """Where the first such integer is in a parsed upload, and its size; None: nowhere."""
    stack = [("", doc)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, _HugeInt):
            digits = len(value.lstrip("-"))
            return f"{where.lstrip('.')}: an integer of {digits} digits is beyond any float"
        if isinstance(value, dict):
            stack.extend((f"{where}.{k}", v) for k, v in reversed(value.items()))
        elif isinstance(value, list):
            stack.extend((f"{where}[{i}]", v) for i, v in reversed(list(enumerate(value))))
    return None


def parse_upload(text: str, filename: str) -> Motion:
    """The clip in `text`, or MotionFormatError naming the upload, frame and field."""
    try:
        doc = json.loads(text, parse_int=_parse_int)
    except (ValueError, RecursionError):
        doc = None  # not JSON, or nested too deeply: the loader says so
    if (huge := _huge_int(doc)) is not None:
        raise MotionFormatError(f"{filename}: {huge}")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "upload.txt"
        path.write_text(text, encoding="utf-8")
        try:
            return load_motion(path)
        except MotionFormatError as e:
            raise MotionFormatError(str(e).replace(str(path), filename)) from None


def summary(m: Motion, name: str, source: str, motion_id: str | None = None) -> MotionOut:
    return MotionOut(
        name=name,
        source=source,
        id=motion_id,
        num_frames=m.num_frames,
        duration=m.duration,
        loop=m.loop,
    )


@router.get("/motions")
def list_motions(s: DbSession) -> list[MotionOut]:
    out = [summary(shipped(n), n, "shipped") for n in shipped_motions()]
    for u in s.scalars(select(MotionUpload).order_by(MotionUpload.name)):
        out.append(
            MotionOut(
                name=u.name,
                source="uploaded",
                id=u.id,
                num_frames=u.num_frames,
                duration=u.duration,
                loop=u.loop,
            )
        )
    return out


@router.get("/motions/{name}")
def get_motion(name: MotionName, s: DbSession) -> MotionDetail:
    motion, source, motion_id = shipped(name), "shipped", None
    if motion is None:
        upload = s.scalar(select(MotionUpload).where(MotionUpload.name == name))
        if upload is None:
            raise HTTPException(404, f"no motion {name!r}")
        motion, source, motion_id = parse_upload(upload.text, name), "uploaded", upload.id
    fps = min(VIEWER_HZ, (VIEWER_MAX_FRAMES - 1) / motion.duration)
    times = np.arange(0.0, motion.duration + 1e-9, 1.0 / fps)[:VIEWER_MAX_FRAMES]
    positions, _ = forward_kinematics(motion.skeleton, motion.sample_pose(times))
    joints = motion.skeleton.joints
    return MotionDetail(
        **summary(motion, name, source, motion_id).model_dump(),
        fps=fps,
        joint_names=[j.name for j in joints],
        parents=[j.parent for j in joints],
        frames=np.round(positions, 4).tolist(),
    )


@router.post(
    "/motions",
    status_code=201,
    responses={
        409: {"description": "name taken"},
        413: {"description": "file too large"},
        422: {"description": "not a valid clip"},
    },
)
def upload_motion(
    s: DbSession,
    settings: AppSettings,
    file: Annotated[UploadFile, File(description="a DeepMimic motion file (JSON)")],
    name: Annotated[str | None, Form(pattern=NAME_PATTERN)] = None,
) -> MotionOut:
    # a plain def: parsing and the database run on a worker thread, not the event loop
    data = file.file.read(settings.max_upload_bytes + 1)
    if len(data) > settings.max_upload_bytes:
        raise HTTPException(
            413, f"motion file is over the limit of {settings.max_upload_bytes} bytes"
        )
    filename = file.filename or "upload"
    name = name or Path(filename).stem.removeprefix("humanoid3d_")
    if not re.match(NAME_PATTERN, name):
        raise HTTPException(422, f"motion name {name!r} must match {NAME_PATTERN}")
    if name in shipped_motions() or s.scalar(
        select(MotionUpload.id).where(MotionUpload.name == name)
    ):
        raise HTTPException(409, f"a motion named {name!r} exists already")
    try:
        text = data.decode("utf-8")
        motion = parse_upload(text, filename)
    except UnicodeDecodeError as e:
        raise HTTPException(422, f"{filename}: not UTF-8 text ({e})") from None
    except MotionFormatError as e:
        raise HTTPException(422, str(e)) from None
    upload = MotionUpload(
        name=name,
        text=text,
        size=len(data),
        num_frames=motion.num_frames,
        duration=motion.duration,
        loop=motion.loop,
    )
    s.add(upload)
    try:
        s.flush()
    except IntegrityError:  # taken by a concurrent upload since the check above
        raise HTTPException(409, f"a motion named {name!r} exists already") from None
    return summary(motion, name, "uploaded", upload.id)
