"""Copy what a run writes into its directory into the database, incrementally.

metrics.jsonl is tailed by byte offset; a file replaced by a resume's truncation (new inode
or shorter) is re-read from the start, and (job, name, step) uniqueness drops the rows
already stored. Checkpoints appear by atomic rename, so a listed file is complete. Clips are
taken once their MP4 is finished (worker.mp4) and unchanged since the previous look.

A poll does a bounded amount of work (a chunk of the log, checkpoints until its deadline): a
run that writes faster than the database takes it must not keep the supervisor from its
heartbeat and its cancel check. The metric rows a job may store are capped (`max_rows`).
"""

import hashlib
import json
import math
import os
import time
from pathlib import Path
from typing import Any

from sqlalchemy import func, select, update

from backend.db import Database
from backend.metricstore import insert_metrics
from backend.models import Checkpoint, Clip, Job, Metric
from backend.retention import Retention, eval_value, prune
from mimic.runs.rundir import RunDir
from worker.mp4 import is_complete_mp4

METRICS_CHUNK = 1 << 20  # bytes of metrics.jsonl read by one look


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
    def __init__(
        self,
        db: Database,
        job_id: int,
        run_dir: Path,
        retention: Retention | None = None,
        eval_key: str = "return.mean",
        max_rows: int = 0,
    ):
        """`retention`: which checkpoints the database keeps (None: all of them); `eval_key`:
        the number of a checkpoint's evaluation record that ranks it; `max_rows`: metric rows
        the job may store over all its attempts (0: no cap)."""
        self.db, self.job_id, self.run_dir = db, job_id, RunDir(run_dir)
        self.retention, self.eval_key, self.max_rows = retention, eval_key, max_rows
        self.rows_refused = False  # the run logged rows past max_rows
        self._offset = 0
        self._inode: int | None = None
        self._clip_seen: dict[str, tuple[int, int]] = {}  # name -> (size, mtime_ns) last look
        self._unscored: dict[str, int] = {}  # checkpoints stored before their evaluation
        with db.session() as s:
            self._checkpoints = set(
                s.scalars(select(Checkpoint.filename).where(Checkpoint.job_id == job_id))
            )
            # files at or below the newest stored step that are not stored were pruned
            self._floor = s.scalar(
                select(func.max(Checkpoint.step)).where(Checkpoint.job_id == job_id)
            )
            self._seq = (
                s.scalar(select(func.max(Checkpoint.seq)).where(Checkpoint.job_id == job_id)) or 0
            )
            self._clips = dict(
                s.execute(select(Clip.name, Clip.sha256).where(Clip.job_id == job_id)).all()
            )
            self.rows = (
                s.scalar(select(func.count()).select_from(Metric).where(Metric.job_id == job_id))
                if max_rows
                else 0
            )

    @property
    def clip_names(self) -> set[str]:
        """Names of the job's clips in the database."""
        return set(self._clips)

    def poll(
        self, final: bool = False, budget_s: float | None = None, newest: int | None = None
    ) -> bool:
        """Store what is new, for about `budget_s` seconds at most (None: all of it); whether
        it is all stored. `newest`: of the checkpoints not stored yet, only the newest N."""
        deadline = None if budget_s is None else time.monotonic() + budget_s
        done = self.metrics(deadline)
        done = self.checkpoints(deadline, newest) and done
        self.clips(final)
        return done

    # -- metrics -------------------------------------------------------------------------
    def metrics(self, deadline: float | None = None) -> bool:
        """Store the log's new rows in chunks until the deadline; whether it is all read."""
        while (more := self._metrics_chunk()) and (deadline is None or time.monotonic() < deadline):
            pass
        return not more

    def _metrics_chunk(self) -> bool:
        """Store one chunk of new rows; whether more of the log is left to read."""
        path = self.run_dir.metrics_file
        try:
            st = path.stat()
        except FileNotFoundError:
            return False
        if st.st_ino != self._inode or st.st_size < self._offset:
            self._inode, self._offset = st.st_ino, 0  # replaced by a truncation: start over
        if st.st_size == self._offset:
            return False
        with path.open("rb") as f:
            f.seek(self._offset)
            chunk = f.read(min(st.st_size - self._offset, METRICS_CHUNK))
        end = chunk.rfind(b"\n") + 1  # only whole lines; the rest is still being written
        if end == 0 and len(chunk) == METRICS_CHUNK:
            end = len(chunk)  # one line longer than a chunk: no metrics row, skip it
        rows: list[dict[str, Any]] = []
        for line in chunk[:end].splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill, then overwritten by the resume
            if isinstance(row, dict):
                rows.extend(metric_rows(self.job_id, row))
        if self.max_rows and self.rows + len(rows) > self.max_rows:
            rows, self.rows_refused = rows[: max(0, self.max_rows - self.rows)], True
        if rows:
            insert_metrics(self.db, rows)
            self.rows += len(rows)
        self._offset += end  # after the insert: a database error re-reads these lines
        return len(chunk) == METRICS_CHUNK

    # -- checkpoints ---------------------------------------------------------------------
    def checkpoints(self, deadline: float | None = None, newest: int | None = None) -> bool:
        """Store new checkpoints, oldest first, until the deadline; whether all are stored.
        `newest`: only the newest N of them (a stopped run's backlog; the rest never are)."""
        if not self.run_dir.checkpoints.is_dir():
            return True
        changed, done = self._score(), True
        new = [
            (step, path)
            for step, path in self.run_dir.checkpoint_files()
            if path.name not in self._checkpoints
            # stored once, then pruned by the retention policy
            and (self._floor is None or step > self._floor)
        ]
        for step, path in new[-newest:] if newest else new:
            if deadline is not None and time.monotonic() > deadline:
                done = False
                break
            try:
                data = path.read_bytes()
            except FileNotFoundError:  # pruned by the run meanwhile
                continue
            score = self._eval_value(step)
            with self.db.session() as s:
                s.add(
                    Checkpoint(
                        job_id=self.job_id,
                        step=step,
                        seq=self._seq + 1,
                        eval_value=score,
                        filename=path.name,
                        size=len(data),
                        sha256=hashlib.sha256(data).hexdigest(),
                        data=data,
                    )
                )
                job = s.get(Job, self.job_id)
                if job.checkpoint_step is None or step > job.checkpoint_step:
                    job.checkpoint_step = step
            self._seq += 1
            self._floor = step
            self._checkpoints.add(path.name)
            if score is None:
                self._unscored[path.name] = step
            changed = True
        if changed and self.retention is not None:
            with self.db.session() as s:
                for name in prune(s, self.job_id, self.retention):
                    self._unscored.pop(name, None)
        return done

    def _eval_value(self, step: int) -> float | None:
        """The run's evaluation of the checkpoint at `step`: eval/iter_<step>.json, or the
        final record (written after the last checkpoint) when it is of that step."""
        for name in (f"iter_{step:08d}", "final"):
            try:
                record = json.loads(self.run_dir.eval_file(name).read_text())
            except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
                continue
            if isinstance(record, dict) and record.get("iteration") == step:
                return eval_value(record, self.eval_key)
        return None

    def _score(self) -> bool:
        """Store evaluations that appeared after their checkpoint; whether any did."""
        found = {}
        for name, step in self._unscored.items():
            if (value := self._eval_value(step)) is not None:
                found[name] = value
        if found:
            with self.db.session() as s:
                for name, value in found.items():
                    s.execute(
                        update(Checkpoint)
                        .where(Checkpoint.job_id == self.job_id, Checkpoint.filename == name)
                        .values(eval_value=value)
                    )
                    del self._unscored[name]
        return bool(found)

    # -- clips ---------------------------------------------------------------------------
    def clips(self, final: bool = False) -> None:
        folder = self.run_dir.clips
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
    """progress.json as the run wrote it ({done, total, unit}: the unit is that of the limit
    that binds, e.g. "iterations", "s", "samples"); None unless done and total are finite
    numbers."""
    try:
        doc = json.loads(RunDir(run_dir).progress_file.read_text())
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    if not isinstance(doc, dict):
        return None
    numbers = [doc.get("done"), doc.get("total")]
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in numbers):
        return None
    if not all(math.isfinite(v) for v in numbers):
        return None
    return {"done": float(numbers[0]), "total": float(numbers[1]), "unit": str(doc.get("unit", ""))}


def finite_json(value: Any, path: str = "") -> tuple[Any, list[str]]:
    """`value` with every non-finite number (NaN, ±Infinity, which JSON columns refuse)
    replaced by None, and the dotted paths of those replaced."""
    if isinstance(value, float) and not math.isfinite(value):
        return None, [path or "."]
    if isinstance(value, dict):
        items = [(k, *finite_json(v, f"{path}.{k}" if path else str(k))) for k, v in value.items()]
        return {k: v for k, v, _ in items}, [p for _, _, found in items for p in found]
    if isinstance(value, list):
        items = [finite_json(v, f"{path}[{i}]") for i, v in enumerate(value)]
        return [v for v, _ in items], [p for _, found in items for p in found]
    return value, []


def read_result(run_dir: Path) -> dict[str, Any] | None:
    """result.json as the run wrote it, made storable: non-finite numbers become null and
    are listed under "non_finite" (a diverged run's NaN loss, say)."""
    try:
        doc = json.loads(RunDir(run_dir).result_file.read_text())
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    if not isinstance(doc, dict):
        return None
    doc, replaced = finite_json(doc)
    if replaced:
        doc["non_finite"] = replaced
    return doc


def log_tail(path: Path, lines: int = 20) -> str:
    try:
        with path.open("rb") as f:
            f.seek(max(0, os.path.getsize(path) - 16384))
            text = f.read().decode(errors="replace")
    except FileNotFoundError:
        return ""
    return "\n".join(text.splitlines()[-lines:])
