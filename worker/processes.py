"""Child processes of a worker: the engine's command, process groups, dying with the parent."""

import ctypes
import os
import resource
import signal
import sys
from pathlib import Path

PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """preexec_fn: SIGTERM when the worker process dies, even by SIGKILL, so a run never
    outlives its supervisor (it checkpoints and exits instead)."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def mimic_command() -> list[str]:
    script = Path(sys.executable).with_name("mimic")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from mimic.cli import main; sys.exit(main())"]


def kill_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def is_run_of(pid: int, run_dir: Path) -> bool:
    """Whether pid is still a `mimic job run` of this directory (pids get reused)."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return b"run" in cmd and str(run_dir).encode() in cmd


def run_preexec(memory_limit_mb: int):
    """preexec_fn of a run: die with the worker, and cap the run's memory (RLIMIT_DATA: heap
    and private anonymous mappings; address-space reservations such as CUDA's do not count),
    so one job's allocation fails inside it instead of taking the machine down."""

    def preexec() -> None:
        die_with_parent()
        if memory_limit_mb > 0:
            limit = memory_limit_mb << 20
            resource.setrlimit(resource.RLIMIT_DATA, (limit, limit))

    return preexec
