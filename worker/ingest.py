"""Copy what a run writes into its directory into the database, incrementally.

metrics.jsonl is tailed by byte offset; a file replaced by a resume's truncation (new inode
or shorter) is re-read from the start, and (job, name, step) uniqueness drops the rows
already stored. Checkpoints appear by atomic rename, so a listed file is complete. Clips are
taken once their MP4 is finished (worker.mp4) and unchanged since the previous look.
"""

import hashlib
import json
import math
import os
import re
from pathlib import Path
from typing import Any

from sqlalchemy import select

from backend.db import Database
from backend.metricstore import insert_metrics
from backend.models import Checkpoint, Clip, Job
from worker.mp4 import is_complete_mp4

CHECKPOINT_NAME = re.compile(r"^ckpt_(\d+)\.pt$")


def checkpoint_step(filename: str) -> int | None:
    m = CHECKPOINT_NAME.match(filename)
    return int(m.group(1)) if m else None


def metric_rows(job_id: int, row: dict[str, Any]) -> list[dict[str, Any]]:
    """One metrics.jsonl object -> one database row per finite numeric metric."""
    step, wall = row.get("step"), row.get("wall_time", 0.0)
    if not isinstance(step, int) or isinstance(step, bool):
        return []
    out = []
    for name, value in row.items():
        if name in ("step", "wall_time") or isinstance(value, bool):
            continue
        if isinstance(value, int | float) and math.isfinite(value):
            out.append(
                {
                    "job_id": job_id,
                    "name": name[:200],
                    "step": step,
                    "wall_time": float(wall),
                    "value": float(value),
                }
            )
    return out


class RunIngest:
    def __init__(self, db: Database, job_id: int, run_dir: Path):
        self.db, self.job_id, self.run_dir = db, job_id, run_dir
        self._offset = 0
        self._inode: int | None = None
        self._clip_seen: dict[str, tuple[int, int]] = {}  # name -> (size, mtime_ns) last look
        with db.session() as s:
            self._checkpoints = set(
                s.scalars(select(Checkpoint.filename).where(Checkpoint.job_id == job_id))
            )
            self._clips = dict(
                s.execute(select(Clip.name, Clip.sha256).where(Clip.job_id == job_id)).all()
            )

    @property
    def clip_names(self) -> set[str]:
        """Names of the job's clips in the database."""
        return set(self._clips)

    def poll(self, final: bool = False) -> None:
        self.metrics()
        self.checkpoints()
        self.clips(final)

    # -- metrics -------------------------------------------------------------------------
    def metrics(self) -> int:
        path = self.run_dir / "metrics.jsonl"
        try:
            st = path.stat()
        except FileNotFoundError:
            return 0
        if st.st_ino != self._inode or st.st_size < self._offset:
            self._inode, self._offset = st.st_ino, 0  # replaced by a truncation: start over
        if st.st_size == self._offset:
            return 0
        with path.open("rb") as f:
            f.seek(self._offset)
            chunk = f.read(st.st_size - self._offset)
        end = chunk.rfind(b"\n") + 1  # only whole lines; the rest is still being written
        rows: list[dict[str, Any]] = []
        for line in chunk[:end].splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill, then overwritten by the resume
            if isinstance(row, dict):
                rows.extend(metric_rows(self.job_id, row))
        self._offset += end
        if rows:
            insert_metrics(self.db, rows)
        return len(rows)

    # -- checkpoints ---------------------------------------------------------------------
    def checkpoints(self) -> None:
        folder = self.run_dir / "checkpoints"
        if not folder.is_dir():
            return
        for path in sorted(folder.iterdir()):
            step = checkpoint_step(path.name)
            if step is None or path.name in self._checkpoints:
                continue
            try:
                data = path.read_bytes()
            except FileNotFoundError:  # pruned by the run meanwhile
                continue
            with self.db.session() as s:
                s.add(
                    Checkpoint(
                        job_id=self.job_id,
                        step=step,
                        filename=path.name,
                        size=len(data),
                        sha256=hashlib.sha256(data).hexdigest(),
                        data=data,
                    )
                )
                job = s.get(Job, self.job_id)
                if job.checkpoint_step is None or step > job.checkpoint_step:
                    job.checkpoint_step = step
            self._checkpoints.add(path.name)

    # -- clips ---------------------------------------------------------------------------
    def clips(self, final: bool = False) -> None:
        folder = self.run_dir / "clips"
        if not folder.is_dir():
            return
        for path in sorted(folder.glob("*.mp4")):
            try:
                st = path.stat()
            except FileNotFoundError:
                continue
            look = (st.st_size, st.st_mtime_ns)
            steady = self._clip_seen.get(path.stem) == look
            self._clip_seen[path.stem] = look
            if not (final or steady) or not is_complete_mp4(path):
                continue
            video = path.read_bytes()
            digest = hashlib.sha256(video).hexdigest()
            if self._clips.get(path.stem) == digest:
                continue
            poster_path = path.with_suffix(".png")
            poster = poster_path.read_bytes() if poster_path.exists() else None
            with self.db.session() as s:
                clip = s.scalar(
                    select(Clip).where(Clip.job_id == self.job_id, Clip.name == path.stem)
                )
                if clip is None:
                    clip = Clip(job_id=self.job_id, name=path.stem)
                    s.add(clip)
                clip.video, clip.poster = video, poster
                clip.size, clip.sha256 = len(video), digest
            self._clips[path.stem] = digest


def read_progress(run_dir: Path) -> dict[str, Any] | None:
    try:
        doc = json.loads((run_dir / "progress.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return doc if isinstance(doc, dict) else None


def read_result(run_dir: Path) -> dict[str, Any] | None:
    try:
        doc = json.loads((run_dir / "result.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return doc if isinstance(doc, dict) else None


def log_tail(path: Path, lines: int = 20) -> str:
    try:
        with path.open("rb") as f:
            f.seek(max(0, os.path.getsize(path) - 16384))
            text = f.read().decode(errors="replace")
    except FileNotFoundError:
        return ""
    return "\n".join(text.splitlines()[-lines:])
