"""What a job's run function gets and may raise, and the exit statuses of `mimic job run`
(docs/run-directory.md). It imports no job kind, so every kind can import it."""

from collections.abc import Callable
from dataclasses import dataclass

from mimic.runs.rundir import RunDir

EXIT_OK, EXIT_BAD_CONFIG, EXIT_STOPPED = 0, 2, 3
EXIT_UNWRITABLE = 4  # the run directory refused a write (read-only, full): worth a retry


class JobStopped(Exception):
    """Raised by a run function that stopped on request after saving its state."""


@dataclass
class JobContext:
    run_dir: RunDir
    stop_requested: bool = False
    # called after each logged step with (step, metrics row): the CLI's progress bar
    on_step: Callable[[int, dict[str, float]], None] | None = None

    def should_stop(self) -> bool:
        return self.stop_requested

    def request_stop(self) -> None:
        self.stop_requested = True

    def progress(self, done: float, total: float, unit: str = "") -> None:
        self.run_dir.progress(done, total, unit)
