"""Run the job of a run directory in this process: `mimic job run RUN_DIR` (and `mimic train`).

SIGTERM sets a stop flag; a long job polls `ctx.should_stop()` between units of work,
writes a checkpoint and returns early; the runner then exits with status 3. A config the
run finds unusable (mimic.errors.ConfigError) exits with status 2 and names the field
(docs/run-directory.md).
"""

import signal
from collections.abc import Callable
from pathlib import Path

from pydantic import ValidationError

from mimic.errors import ConfigError
from mimic.jobs.context import EXIT_BAD_CONFIG, EXIT_OK, EXIT_STOPPED, JobContext, JobStopped
from mimic.jobs.kinds import get_kind
from mimic.jobs.rundir import RunDir


def run_job(
    path: str | Path, on_step: Callable[[int, dict[str, float]], None] | None = None
) -> int:
    run_dir = RunDir(path)
    try:
        kind_name, raw = run_dir.read_job()
        kind = get_kind(kind_name)
        config = kind.config_model.model_validate(raw)
    except (OSError, ValueError, KeyError, ValidationError) as e:
        print(f"job rejected: {e}", flush=True)
        return EXIT_BAD_CONFIG
    ctx = JobContext(run_dir, on_step=on_step)
    previous = signal.signal(signal.SIGTERM, lambda *_: ctx.request_stop())
    try:
        result = kind.run_function()(config, ctx)
    except JobStopped:
        return EXIT_STOPPED
    except ConfigError as e:
        print(f"job config error in {e.field}: {e.message}", flush=True)
        return EXIT_BAD_CONFIG
    finally:
        signal.signal(signal.SIGTERM, previous)
    run_dir.write_result(result or {})
    return EXIT_OK
