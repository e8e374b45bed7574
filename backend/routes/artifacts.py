"""Clips (MP4 with HTTP Range, poster PNG) and checkpoints, addressed by opaque id."""

import re
from collections.abc import Iterator
from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Request, Response
from fastapi.responses import StreamingResponse
from sqlalchemy import func, select

from backend.db import Database
from backend.deps import DbSession, job_or_404
from backend.models import Checkpoint, Clip
from backend.schemas import CheckpointOut, ClipOut, OpaqueId, RowId

router = APIRouter(tags=["artifacts"])
RANGE = re.compile(r"^bytes=(\d*)-(\d*)$")
DOWNLOAD_CHUNK = 1 << 20


def clip_out(c: Clip, has_poster: bool) -> ClipOut:
    return ClipOut(
        id=c.id,
        job_id=c.job_id,
        name=c.name,
        size=c.size,
        created_at=c.created_at,
        video_url=f"/api/clips/{c.id}/video",
        poster_url=f"/api/clips/{c.id}/poster" if has_poster else None,
    )


@router.get("/jobs/{job_id}/clips")
def list_clips(job_id: RowId, s: DbSession) -> list[ClipOut]:
    job_or_404(s, job_id)
    rows = s.execute(
        select(Clip, Clip.poster.is_not(None)).where(Clip.job_id == job_id).order_by(Clip.name)
    ).all()
    return [clip_out(c, p) for c, p in rows]


def parse_range(header: str, size: int) -> tuple[int, int] | None:
    """(first, last) byte of a single `bytes=` range; None: serve the whole file.
    Raises 416 for a range that cannot be satisfied."""
    m = RANGE.match(header.strip())
    if m is None:
        return None  # multiple or foreign ranges: RFC 9110 lets us ignore the header
    first, last = m.groups()
    if not first and not last:
        return None
    if not first:  # suffix: the last N bytes
        n = int(last)
        if n == 0:
            raise HTTPException(416, "empty suffix range", {"Content-Range": f"bytes */{size}"})
        return max(0, size - n), size - 1
    a = int(first)
    b = min(int(last), size - 1) if last else size - 1
    if a >= size or (last and int(last) < a):
        raise HTTPException(
            416, f"range {header} outside 0-{size - 1}", {"Content-Range": f"bytes */{size}"}
        )
    return a, b


@router.get(
    "/clips/{clip_id}/video",
    response_class=Response,
    responses={
        200: {"content": {"video/mp4": {}}},
        206: {"description": "the requested byte range"},
        416: {"description": "range not satisfiable"},
    },
)
def clip_video(
    clip_id: OpaqueId, s: DbSession, range: Annotated[str | None, Header(max_length=200)] = None
) -> Response:
    size = s.scalar(select(Clip.size).where(Clip.id == clip_id))
    if size is None:
        raise HTTPException(404, f"no clip {clip_id}")
    headers = {"Accept-Ranges": "bytes", "Cache-Control": "private, max-age=3600"}
    span = parse_range(range, size) if range else None
    if span is None:
        data = s.scalar(select(Clip.video).where(Clip.id == clip_id))
        return Response(data, 200, headers, media_type="video/mp4")
    a, b = span
    # only the requested bytes leave the database (substr is 1-based on both dialects)
    data = s.scalar(select(func.substr(Clip.video, a + 1, b - a + 1)).where(Clip.id == clip_id))
    headers["Content-Range"] = f"bytes {a}-{b}/{size}"
    return Response(bytes(data), 206, headers, media_type="video/mp4")


@router.get(
    "/clips/{clip_id}/poster",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}},
)
def clip_poster(clip_id: OpaqueId, s: DbSession) -> Response:
    row = s.execute(select(Clip.poster).where(Clip.id == clip_id)).first()
    if row is None or row[0] is None:
        raise HTTPException(404, f"no poster for clip {clip_id}")
    return Response(
        row[0], media_type="image/png", headers={"Cache-Control": "private, max-age=3600"}
    )


@router.get("/jobs/{job_id}/checkpoints")
def list_checkpoints(job_id: RowId, s: DbSession) -> list[CheckpointOut]:
    job_or_404(s, job_id)
    rows = s.scalars(
        select(Checkpoint).where(Checkpoint.job_id == job_id).order_by(Checkpoint.step)
    ).all()
    return [
        CheckpointOut(
            id=c.id,
            job_id=c.job_id,
            step=c.step,
            filename=c.filename,
            size=c.size,
            sha256=c.sha256,
            created_at=c.created_at,
            download_url=f"/api/checkpoints/{c.id}/download",
        )
        for c in rows
    ]


@router.get(
    "/checkpoints/{checkpoint_id}/download",
    response_class=StreamingResponse,
    responses={200: {"content": {"application/octet-stream": {}}}},
)
def download_checkpoint(checkpoint_id: OpaqueId, s: DbSession, request: Request) -> Response:
    """Streamed DOWNLOAD_CHUNK bytes at a time, each read on its own: a checkpoint of any size
    costs the server one chunk of memory and holds no database connection between chunks."""
    row = s.execute(
        select(Checkpoint.filename, Checkpoint.size, Checkpoint.job_id).where(
            Checkpoint.id == checkpoint_id
        )
    ).first()
    if row is None:
        raise HTTPException(404, f"no checkpoint {checkpoint_id}")
    filename, size, job_id = row
    db: Database = request.app.state.db

    def chunks() -> Iterator[bytes]:
        for offset in range(0, size, DOWNLOAD_CHUNK):
            # substr is 1-based on both dialects (bytes of a BLOB on SQLite, of a bytea here)
            part = func.substr(Checkpoint.data, offset + 1, DOWNLOAD_CHUNK)
            with db.read_session() as s:
                data = s.scalar(select(part).where(Checkpoint.id == checkpoint_id))
            if data is None:  # pruned meanwhile: the body ends short of its Content-Length
                return
            yield bytes(data)

    headers = {
        "Content-Disposition": f'attachment; filename="job{job_id}_{filename}"',
        "Content-Length": str(size),
    }
    return StreamingResponse(chunks(), media_type="application/octet-stream", headers=headers)
