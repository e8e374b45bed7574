"""A run directory (docs/run-directory.md): job file, metrics log, progress, checkpoints, clips."""

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import yaml

from mimic.atomic import write_atomic

JOB_FILE = "job.yaml"
OWNER_FILE = "owner"  # the identity of the service job the directory belongs to


class ForeignRunDir(ValueError):
    """The directory belongs to another job: it must not be resumed or written."""


class RunDir:
    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._started = time.monotonic()
        self._wall_offset = 0.0  # wall time already spent before a resume

    # -- layout --------------------------------------------------------------------------
    @property
    def job_file(self) -> Path:
        return self.path / JOB_FILE

    @property
    def metrics_file(self) -> Path:
        return self.path / "metrics.jsonl"

    @property
    def checkpoints(self) -> Path:
        return self._subdir("checkpoints")

    @property
    def clips(self) -> Path:
        return self._subdir("clips")

    @property
    def evals(self) -> Path:
        return self._subdir("eval")

    def _subdir(self, name: str) -> Path:
        d = self.path / name
        d.mkdir(parents=True, exist_ok=True)
        return d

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
        write_atomic(self.path / "progress.json", json.dumps(doc).encode())

    # -- checkpoints ---------------------------------------------------------------------
    def checkpoint_path(self, step: int) -> Path:
        return self.checkpoints / f"ckpt_{step:08d}.pt"

    def mark_latest(self, path: Path) -> None:
        """Call after the checkpoint file itself has been written atomically."""
        write_atomic(self.checkpoints / "latest", path.name.encode())

    def latest_checkpoint(self) -> Path | None:
        marker = self.path / "checkpoints" / "latest"
        if not marker.exists():
            return None
        path = self.path / "checkpoints" / marker.read_text().strip()
        return path if path.exists() else None

    # -- result --------------------------------------------------------------------------
    def write_result(self, result: dict[str, Any]) -> None:
        write_atomic(self.path / "result.json", json.dumps(result, indent=2).encode())

    def read_result(self) -> dict[str, Any] | None:
        path = self.path / "result.json"
        return json.loads(path.read_text()) if path.exists() else None
