"""What one job may take while it runs, checked by its supervisor at every poll.

- `job_max_run_dir_mb`: bytes in its run directory (checkpoints, logs, clips), re-measured
  every DIR_SCAN_S;
- `job_max_checkpoints_per_min`: checkpoints it writes in any 60 s (each one is read and
  stored, and every `checkpoint_keep_every`-th is kept in the database for good);
- `job_max_metric_rows`: metric rows stored over all its attempts (counted by the ingest);
- `run_memory_limit_mb`: the resident memory of all its processes together, the run's
  process group and the evaluation-clip render's (each process is also capped on its own by
  RLIMIT_DATA, which catches a sudden allocation between two looks).

A job over one fails with a message naming the setting; a quota is 0 for none.
"""

import os
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from backend.settings import Settings
from mimic.runs.rundir import RunDir, checkpoint_step
from worker.ingest import RunIngest

DIR_SCAN_S = 1.0
RATE_WINDOW_S = 60.0
PAGE = os.sysconf("SC_PAGE_SIZE")


def tree_bytes(folder: Path) -> int:
    """Apparent size of the files under folder (files vanishing meanwhile count 0)."""
    total, todo = 0, [folder]
    while todo:
        try:
            entries = list(os.scandir(todo.pop()))
        except OSError:
            continue
        for entry in entries:
            try:
                if entry.is_dir(follow_symlinks=False):
                    todo.append(Path(entry.path))
                else:
                    total += entry.stat(follow_symlinks=False).st_size
            except OSError:
                continue
    return total


def group_rss(pgids: set[int]) -> int:
    """Resident bytes of every process whose process group is one of pgids."""
    total = 0
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat", "rb") as f:
                stat = f.read()
        except OSError:
            continue
        # fields after the parenthesised command name: state ppid pgrp ... rss is the 22nd
        fields = stat[stat.rfind(b")") + 2 :].split()
        if int(fields[2]) in pgids:
            total += int(fields[21]) * PAGE
    return total


def _mib(n: int) -> str:
    return f"{n / 2**20:,.0f} MiB"


@dataclass
class RunQuotas:
    run_dir: Path
    max_dir_bytes: int
    max_checkpoints_per_min: int
    max_metric_rows: int
    max_memory_bytes: int

    @classmethod
    def from_settings(cls, settings: Settings, run_dir: Path) -> "RunQuotas":
        return cls(
            run_dir,
            settings.job_max_run_dir_mb << 20,
            settings.job_max_checkpoints_per_min,
            settings.job_max_metric_rows,
            settings.run_memory_limit_mb << 20,
        )

    def __post_init__(self) -> None:
        self._seen = set(self._checkpoint_names())  # an earlier attempt's count for nothing
        self._written: deque[float] = deque()
        self._scanned_at = float("-inf")

    def _checkpoint_names(self) -> list[str]:
        try:
            names = os.listdir(RunDir(self.run_dir).checkpoints)
        except OSError:
            return []
        return [n for n in names if checkpoint_step(n) is not None]

    def exceeded(self, ingest: RunIngest, pgids: set[int]) -> str | None:
        """Why the job is over a quota now, or None."""
        now = time.monotonic()
        if self.max_metric_rows and ingest.rows_refused:
            return (
                f"quota exceeded: the run logged more than {self.max_metric_rows:,} metric rows "
                "(job_max_metric_rows)"
            )
        if self.max_checkpoints_per_min:
            new = [n for n in self._checkpoint_names() if n not in self._seen]
            self._seen.update(new)
            self._written.extend([now] * len(new))
            while self._written and now - self._written[0] > RATE_WINDOW_S:
                self._written.popleft()
            if len(self._written) > self.max_checkpoints_per_min:
                return (
                    f"quota exceeded: {len(self._written)} checkpoints written within "
                    f"{RATE_WINDOW_S:.0f} s, more than job_max_checkpoints_per_min = "
                    f"{self.max_checkpoints_per_min}"
                )
        if self.max_dir_bytes and now - self._scanned_at >= DIR_SCAN_S:
            self._scanned_at = now
            size = tree_bytes(self.run_dir)
            if size > self.max_dir_bytes:
                return (
                    f"quota exceeded: the run directory holds {_mib(size)}, more than "
                    f"job_max_run_dir_mb = {self.max_dir_bytes >> 20}"
                )
        if self.max_memory_bytes:
            rss = group_rss(pgids)
            if rss > self.max_memory_bytes:
                return (
                    f"memory limit exceeded: the run's processes hold {_mib(rss)} together, "
                    f"more than run_memory_limit_mb = {self.max_memory_bytes >> 20}"
                )
        return None
