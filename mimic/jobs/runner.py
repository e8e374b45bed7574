"""Run the job of a run directory in this process: `mimic job run RUN_DIR`.

SIGTERM sets a stop flag; a long job polls `ctx.should_stop()` between units of work,
writes a checkpoint and returns early; the runner then exits with status 3 (docs/run-directory.md).
"""

import signal
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from mimic.jobs.kinds import get_kind
from mimic.jobs.rundir import RunDir

EXIT_OK, EXIT_BAD_CONFIG, EXIT_STOPPED = 0, 2, 3


class JobStopped(Exception):
    """Raised by a run function that stopped on request after saving its state."""


@dataclass
class JobContext:
    run_dir: RunDir
    stop_requested: bool = False

    def should_stop(self) -> bool:
        return self.stop_requested

    def request_stop(self) -> None:
        self.stop_requested = True

    def progress(self, done: float, total: float, unit: str = "") -> None:
        self.run_dir.progress(done, total, unit)


def run_job(path: str | Path) -> int:
    run_dir = RunDir(path)
    try:
        kind_name, raw = run_dir.read_job()
        kind = get_kind(kind_name)
        config = kind.config_model.model_validate(raw)
    except (OSError, ValueError, KeyError, ValidationError) as e:
        print(f"job rejected: {e}", flush=True)
        return EXIT_BAD_CONFIG
    ctx = JobContext(run_dir)
    previous = signal.signal(signal.SIGTERM, lambda *_: ctx.request_stop())
    try:
        result = kind.run_function()(config, ctx)
    except JobStopped:
        return EXIT_STOPPED
    finally:
        signal.signal(signal.SIGTERM, previous)
    run_dir.write_result(result or {})
    return EXIT_OK
