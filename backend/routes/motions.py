"""Motion clips: the shipped ones and uploads (validated by the engine's loader), with joint
positions sampled at 30 Hz for a 3D viewer (numpy forward kinematics; no MuJoCo here).

A `.bvh` upload is retargeted onto the humanoid (mimic.motion.bvh_import) and stored as the
clip it becomes, with its quality report and its source skeleton for the viewer. The report's
open-loop PD-tracking check needs MuJoCo, which this process never loads: a child process runs
it (backend/pd_check.py), as `mimic motion import` does in its own.
"""

import json
import math
import re
import tempfile
from collections.abc import Callable
from functools import lru_cache, partial
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import APIRouter, Depends, File, Form, HTTPException, UploadFile
from fastapi import Path as PathParam
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from backend.deps import AppSettings, DbSession
from backend.models import MotionUpload
from backend.pd_check import pd_tracking_in_child
from backend.schemas import MotionDetail, MotionOut, SourceSkeleton
from mimic.characters import forward_kinematics
from mimic.motion import Motion, MotionFormatError, load_motion, shipped_motions
from mimic.motion.bvh_import import MAX_FPS, Imported, import_bvh

router = APIRouter(tags=["motions"])
VIEWER_HZ = 30.0
VIEWER_MAX_FRAMES = 3600  # a longer clip is shown at a lower rate: the response stays bounded
# not "." or "..", and never starting with a dot: a name may end up in a file name
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}$"
MotionName = Annotated[str, PathParam(pattern=NAME_PATTERN)]
# the built-in joint maps only: a name here must never reach choose_map as a server path
Skeleton = Literal["auto", "cmu", "mixamo", "lafan1", "humanoid"]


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


def is_bvh(filename: str, data: bytes) -> bool:
    return filename.lower().endswith(".bvh") or data.lstrip()[:9] == b"HIERARCHY"


def viewer_times(duration: float) -> tuple[float, np.ndarray]:
    """The viewer's rate and instants for a clip of `duration` s (at most VIEWER_MAX_FRAMES)."""
    fps = min(VIEWER_HZ, (VIEWER_MAX_FRAMES - 1) / duration)
    return fps, np.arange(0.0, duration + 1e-9, 1.0 / fps)[:VIEWER_MAX_FRAMES]


def source_skeleton(motion: Motion, got: Imported) -> dict:
    """The mapped source joints at the viewer's instants of the clip, each joined to its
    nearest mapped humanoid ancestor (a wrist the map leaves out is simply not drawn)."""
    joints = [j for j in motion.skeleton.joints if j.name in got.source_positions]
    index = {j.id: i for i, j in enumerate(joints)}
    parents = []
    for j in joints:
        p = j.parent
        while p >= 0 and p not in index:
            p = motion.skeleton.joints[p].parent
        parents.append(index.get(p, -1))
    _, times = viewer_times(motion.duration)
    src = np.stack([got.source_positions[j.name] for j in joints], axis=1)  # (N, J, 3)
    src_times = np.arange(len(src)) * got.source_frame_time
    columns = [np.interp(times, src_times, c) for c in src.reshape(len(src), -1).T]
    frames = np.stack(columns, axis=-1).reshape(len(times), len(joints), 3)
    return SourceSkeleton(
        joint_names=[j.name for j in joints], parents=parents, frames=np.round(frames, 4).tolist()
    ).model_dump()


class BvhOptions:
    """The import's settings from the upload form (mimic motion import's options)."""

    def __init__(
        self,
        skeleton: Annotated[Skeleton | None, Form(description="BVH: joint map")] = None,
        fps: Annotated[float | None, Form(ge=1.0, le=MAX_FPS, description="BVH: clip rate")] = None,
        units: Annotated[Literal["auto", "m", "cm", "mm", "in"] | None, Form()] = None,
        up: Annotated[Literal["auto", "x", "y", "z"] | None, Form()] = None,
        loop: Annotated[Literal["auto", "wrap", "none"] | None, Form()] = None,
    ):
        self.given = {
            k: v
            for k, v in dict(skeleton=skeleton, fps=fps, units=units, up=up, loop=loop).items()
            if v is not None
        }


def import_upload(
    data: bytes,
    filename: str,
    options: dict,
    joint_map: tuple[bytes, str] | None,
    pd_check: Callable[[Path], dict] | None = None,
) -> tuple[Motion, str, dict, dict]:
    """(clip, clip file text, report, source skeleton) of a BVH upload, or MotionFormatError
    naming the upload (and the joint map), line and field. `pd_check`: see above."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "upload.bvh"
        path.write_bytes(data)
        names = {str(path): filename}  # errors name the temporary files: say the uploads'
        if joint_map is not None:
            map_path = Path(tmp) / "map.yaml"
            map_path.write_bytes(joint_map[0])
            names[str(map_path)] = joint_map[1]
            options = {**options, "skeleton": str(map_path)}
        try:
            got = import_bvh(path, **options, pd_check=pd_check)
        except MotionFormatError as e:
            message = str(e)
            for tmp_name, upload_name in names.items():
                message = message.replace(tmp_name, upload_name)
            raise MotionFormatError(message) from None
    # the clip loader's verdict on what the import made (a source past any float, say)
    motion = parse_upload(got.text, f"{filename} (retargeted)")
    source = {**got.report["source"], "file": filename}
    if joint_map is not None:  # a map is named after its file (mimic motion import's way)
        source["skeleton_map"] = Path(joint_map[1]).stem
    report = {**got.report, "source": source}
    return motion, got.text, report, source_skeleton(motion, got)


def summary(m: Motion, name: str, source: str, motion_id: str | None = None) -> MotionOut:
    return MotionOut(
        name=name,
        source=source,
        id=motion_id,
        num_frames=m.num_frames,
        duration=m.duration,
        loop=m.loop,
    )


def upload_source(u: MotionUpload) -> str:
    return "uploaded" if u.import_report is None else "imported"


@router.get("/motions")
def list_motions(s: DbSession) -> list[MotionOut]:
    out = [summary(shipped(n), n, "shipped") for n in shipped_motions()]
    for u in s.scalars(select(MotionUpload).order_by(MotionUpload.name)):
        out.append(
            MotionOut(
                name=u.name,
                source=upload_source(u),
                id=u.id,
                num_frames=u.num_frames,
                duration=u.duration,
                loop=u.loop,
            )
        )
    return out


@router.get("/motions/{name}")
def get_motion(name: MotionName, s: DbSession) -> MotionDetail:
    motion, source, motion_id, upload = shipped(name), "shipped", None, None
    if motion is None:
        upload = s.scalar(select(MotionUpload).where(MotionUpload.name == name))
        if upload is None:
            raise HTTPException(404, f"no motion {name!r}")
        motion, source, motion_id = (
            parse_upload(upload.text, name),
            upload_source(upload),
            upload.id,
        )
    fps, times = viewer_times(motion.duration)
    positions, _ = forward_kinematics(motion.skeleton, motion.sample_pose(times))
    joints = motion.skeleton.joints
    return MotionDetail(
        **summary(motion, name, source, motion_id).model_dump(),
        fps=fps,
        joint_names=[j.name for j in joints],
        parents=[j.parent for j in joints],
        frames=np.round(positions, 4).tolist(),
        import_report=upload.import_report if upload else None,
        source_skeleton=upload.source_frames if upload else None,
    )


@router.post(
    "/motions",
    status_code=201,
    responses={
        409: {"description": "name taken"},
        413: {"description": "file too large"},
        422: {"description": "not a valid clip or BVH file"},
    },
)
def upload_motion(
    s: DbSession,
    settings: AppSettings,
    file: Annotated[
        UploadFile, File(description="a DeepMimic motion file (JSON), or a .bvh to import")
    ],
    bvh: Annotated[BvhOptions, Depends()],
    name: Annotated[str | None, Form(pattern=NAME_PATTERN)] = None,
    joint_map: Annotated[
        UploadFile | None, File(description="BVH: a YAML joint map (instead of skeleton)")
    ] = None,
) -> MotionOut:
    # a plain def: parsing and the database run on a worker thread, not the event loop
    data = read_limited(file, settings.max_upload_bytes, "motion file")
    filename = file.filename or "upload"
    bvh_file = is_bvh(filename, data)
    if not bvh_file and (bvh.given or joint_map is not None):
        raise HTTPException(422, f"{filename}: import options apply to .bvh files only")
    if joint_map is not None and "skeleton" in bvh.given:
        raise HTTPException(422, "give either skeleton or joint_map, not both")
    name = name or Path(filename).stem.removeprefix("humanoid3d_")
    if not re.match(NAME_PATTERN, name):
        raise HTTPException(422, f"motion name {name!r} must match {NAME_PATTERN}")
    if name in shipped_motions() or s.scalar(
        select(MotionUpload.id).where(MotionUpload.name == name)
    ):
        raise HTTPException(409, f"a motion named {name!r} exists already")
    # end the transaction: on SQLite it holds the write lock, which the import and its physics
    # check (seconds) must not (the insert below finds a name taken meanwhile)
    s.rollback()
    check = None
    if settings.motion_check_timeout_s > 0:
        check = partial(pd_tracking_in_child, settings=settings)
    report = figure = None
    try:
        if bvh_file:
            the_map = None
            if joint_map is not None:
                map_data = read_limited(joint_map, settings.max_upload_bytes, "joint map")
                the_map = (map_data, joint_map.filename or "joint_map.yaml")
            motion, text, report, figure = import_upload(data, filename, bvh.given, the_map, check)
        else:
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
        import_report=report,
        source_frames=figure,
    )
    s.add(upload)
    try:
        s.flush()
    except IntegrityError:  # taken by a concurrent upload since the check above
        raise HTTPException(409, f"a motion named {name!r} exists already") from None
    return summary(motion, name, upload_source(upload), upload.id)


def read_limited(file: UploadFile, limit: int, what: str) -> bytes:
    data = file.file.read(limit + 1)
    if len(data) > limit:
        raise HTTPException(413, f"{what} is over the limit of {limit} bytes")
    return data
