"""A run directory (docs/run-directory.md): job file, metrics log, progress, checkpoints, clips."""

import json
import math
import os
import re
import time
from pathlib import Path
from typing import Any

import yaml

from mimic.atomic import write_atomic

JOB_FILE = "job.yaml"
OWNER_FILE = "owner"  # the identity of the service job the directory belongs to
CHECKPOINT_NAME = re.compile(r"^ckpt_(\d+)\.pt$")


def checkpoint_step(filename: str) -> int | None:
    """The step of a checkpoint file's name (ckpt_<step>.pt), None for any other name."""
    m = CHECKPOINT_NAME.match(filename)
    return int(m.group(1)) if m else None


class ForeignRunDir(ValueError):
    """The directory belongs to another job: it must not be resumed or written."""


class RunDir:
    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._started = time.monotonic()
        self._wall_offset = 0.0  # wall time already spent before a resume

    # -- layout: every path a reader (the worker, the API) looks at; nothing is created ---
    @property
    def job_file(self) -> Path:
        return self.path / JOB_FILE

    @property
    def metrics_file(self) -> Path:
        return self.path / "metrics.jsonl"

    @property
    def progress_file(self) -> Path:
        return self.path / "progress.json"

    @property
    def result_file(self) -> Path:
        return self.path / "result.json"

    @property
    def log_file(self) -> Path:
        """The run's stdout and stderr, as the worker or a local sweep runs it."""
        return self.path / "log.txt"

    @property
    def checkpoints(self) -> Path:
        return self.path / "checkpoints"

    @property
    def clips(self) -> Path:
        return self.path / "clips"

    @property
    def evals(self) -> Path:
        return self.path / "eval"

    @property
    def eval_clips_log(self) -> Path:
        """The output of the worker's evaluation-clip renders."""
        return self.path / "eval_clips.log"

    def clip_file(self, name: str) -> Path:
        return self.clips / f"{name}.mp4"

    def eval_file(self, name: str) -> Path:
        return self.evals / f"{name}.json"

    def checkpoint_files(self) -> list[tuple[int, Path]]:
        """(step, path) of every ckpt_<step>.pt, oldest first."""
        if not self.checkpoints.is_dir():
            return []
        found = [(checkpoint_step(p.name), p) for p in self.checkpoints.iterdir()]
        return sorted((step, p) for step, p in found if step is not None)

    @staticmethod
    def writable(path: Path) -> Path:
        """`path` with its folder made: for a file about to be written into the layout."""
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    # -- job -----------------------------------------------------------------------------
    def claim(self, owner: str) -> None:
        """Record `owner` as this directory's job, or check that it is the one recorded; a
        directory with files but no owner is foreign too (never taken over)."""
        path = self.path / OWNER_FILE
        if path.is_file():
            recorded = path.read_text().strip()
            if recorded != owner:
                raise ForeignRunDir(f"{self.path} belongs to job {recorded}, not {owner}")
            return
        if self.path.is_dir() and any(self.path.iterdir()):
            raise ForeignRunDir(f"{self.path} holds another run (no {OWNER_FILE} file)")
        self.path.mkdir(parents=True, exist_ok=True)
        write_atomic(path, owner.encode())

    def write_job(self, kind: str, config: dict[str, Any]) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        text = yaml.safe_dump({"kind": kind, "config": config}, sort_keys=False)
        write_atomic(self.job_file, text.encode())

    def read_job(self) -> tuple[str, dict[str, Any]]:
        doc = yaml.safe_load(self.job_file.read_text())
        if not isinstance(doc, dict) or "kind" not in doc or "config" not in doc:
            raise ValueError(f"{self.job_file}: expected a mapping with 'kind' and 'config'")
        return doc["kind"], doc["config"] or {}

    # -- metrics and progress ------------------------------------------------------------
    def resume_wall_time(self, seconds: float) -> None:
        """Continue the wall-time axis of a resumed run where its checkpoint left it."""
        self._wall_offset = seconds
        self._started = time.monotonic()

    def wall_time(self) -> float:
        return self._wall_offset + time.monotonic() - self._started

    def log_metrics(self, step: int, values: dict[str, float]) -> None:
        """Append one row; non-finite values are dropped (JSON cannot carry them)."""
        row: dict[str, Any] = {"step": int(step), "wall_time": round(self.wall_time(), 4)}
        for name, value in values.items():
            v = float(value)
            if math.isfinite(v):
                row[name] = v
        with self.metrics_file.open("a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()

    def read_metrics(self) -> list[dict[str, Any]]:
        if not self.metrics_file.exists():
            return []
        rows = []
        for line in self.metrics_file.read_text().splitlines():
            if line.strip():
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError:  # a line cut short by a kill: ignore it
                    continue
        return rows

    def truncate_metrics_after(self, step: int) -> None:
        """Drop rows beyond a checkpoint's step before resuming, so steps never repeat."""
        rows = [r for r in self.read_metrics() if r["step"] <= step]
        write_atomic(self.metrics_file, "".join(json.dumps(r) + "\n" for r in rows).encode())

    def progress(self, done: float, total: float, unit: str = "") -> None:
        doc = {"done": done, "total": total, "unit": unit}
        write_atomic(self.progress_file, json.dumps(doc).encode())

    # -- checkpoints ---------------------------------------------------------------------
    def checkpoint_path(self, step: int) -> Path:
        return self.writable(self.checkpoints / f"ckpt_{step:08d}.pt")

    def mark_latest(self, path: Path) -> None:
        """Call after the checkpoint file itself has been written atomically."""
        write_atomic(self.writable(self.checkpoints / "latest"), path.name.encode())

    def latest_checkpoint(self) -> Path | None:
        marker = self.checkpoints / "latest"
        if not marker.exists():
            return None
        path = self.checkpoints / marker.read_text().strip()
        return path if path.exists() else None

    # -- result --------------------------------------------------------------------------
    def write_result(self, result: dict[str, Any]) -> None:
        write_atomic(self.result_file, json.dumps(result, indent=2).encode())

    def read_result(self) -> dict[str, Any] | None:
        path = self.result_file
        return json.loads(path.read_text()) if path.exists() else None
