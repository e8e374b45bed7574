"""A run's memory cap (run_memory_limit_mb, RLIMIT_DATA): an allocation past it fails inside
the run (MemoryError), the same allocation under no cap succeeds (real processes)."""

import subprocess
import sys

from worker.processes import run_preexec

ALLOCATE = "import sys; b = bytearray(400 << 20); b[::4096] = b'x' * len(b[::4096]); print('ok')"


def run(limit_mb: int) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", ALLOCATE],
        preexec_fn=run_preexec(limit_mb),
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_an_allocation_past_the_cap_fails_in_the_run():
    capped = run(200)
    assert capped.returncode == 1 and "MemoryError" in capped.stderr
    free = run(0)
    assert free.returncode == 0 and free.stdout.strip() == "ok"
