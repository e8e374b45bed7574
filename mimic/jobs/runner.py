"""Run the job of a run directory in this process: `mimic job run RUN_DIR` (and `mimic train`).

SIGTERM sets a stop flag; a long job polls `ctx.should_stop()` between units of work,
writes a checkpoint and returns early; the runner then exits with status 3. A config the
run finds unusable (mimic.errors.ConfigError) exits with status 2 and names the field
(docs/run-directory.md). A write its run directory refuses (read-only for a while, or full)
exits with status 4, which the service retries.
"""

import errno
import os
import signal
import tempfile
from collections.abc import Callable
from pathlib import Path

from pydantic import ValidationError

from mimic.errors import ConfigError
from mimic.jobs.kinds import get_kind
from mimic.runs.context import (
    EXIT_BAD_CONFIG,
    EXIT_OK,
    EXIT_STOPPED,
    EXIT_UNWRITABLE,
    JobContext,
    JobStopped,
)
from mimic.runs.rundir import RunDir

REFUSED_WRITE = {errno.EPERM, errno.EACCES, errno.EROFS, errno.ENOSPC, errno.EDQUOT}


def refused_write(e: Exception, run_dir: RunDir) -> bool:
    """Whether e is the run directory refusing a write (not, say, a missing input file): an
    OSError of a file in it, or any error (torch.save's is a RuntimeError) while the
    directory refuses a new file."""
    if isinstance(e, OSError) and e.errno in REFUSED_WRITE and e.filename is not None:
        if Path(os.path.abspath(e.filename)).is_relative_to(os.path.abspath(run_dir.path)):
            return True
    try:
        fd, name = tempfile.mkstemp(prefix=".probe-", dir=run_dir.path)
        os.close(fd)
        os.unlink(name)
    except OSError:
        return True
    return False


def host_misfit(config) -> tuple[tuple[str, ...], str] | None:
    """(field, why) when this machine cannot run the config as asked: more env worker
    processes than the CPU cores it may use (each would contend for a core)."""
    workers = getattr(getattr(config, "rollout", None), "num_workers", 0)
    cores = len(os.sched_getaffinity(0))
    if workers > cores:
        why = f"{workers} env worker processes, more than the {cores} CPU cores of this machine"
        return ("rollout", "num_workers"), why
    return None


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
    if misfit := host_misfit(config):
        print(f"job rejected: {'.'.join(misfit[0])}: {misfit[1]}", flush=True)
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
    except Exception as e:
        if not refused_write(e, run_dir):
            raise
        return _unwritable(e)
    finally:
        signal.signal(signal.SIGTERM, previous)
    try:
        run_dir.write_result(result or {})
    except OSError as e:
        if not refused_write(e, run_dir):
            raise
        return _unwritable(e)
    return EXIT_OK


def _unwritable(e: Exception) -> int:
    try:  # (the log itself may be what refuses)
        print(f"run directory not writable: {e}", flush=True)
    except OSError:
        pass
    return EXIT_UNWRITABLE
