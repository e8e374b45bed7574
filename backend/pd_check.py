"""The open-loop PD-tracking check of a BVH upload's clip (`mimic motion check`), run in a
child process: the API process never loads MuJoCo (its memory and start-up stay small, and a
physics crash cannot take it down).

One check runs at a time (each is a few seconds of physics on one core; a burst of uploads
queues instead of taking every core), each within `motion_check_timeout_s` and under
`run_memory_limit_mb` of heap (RLIMIT_DATA, as a run's processes). A check that cannot finish
puts its reason in the report in place of figures: the clip itself has passed the loader, and
the check is a diagnostic of it, not a condition of storing it.
"""

import json
import resource
import subprocess
import sys
import threading
from pathlib import Path

from backend.settings import Settings

_ONE_AT_A_TIME = threading.BoundedSemaphore(1)
COMMAND = [sys.executable, "-m", "mimic.cli", "motion", "check", "--json"]


def pd_tracking_in_child(clip: Path, settings: Settings) -> dict:
    """mimic.envs.pd_tracking's figures for the clip file, or {"error": why not}."""
    limit_mb = settings.run_memory_limit_mb

    def preexec() -> None:
        if limit_mb > 0:
            resource.setrlimit(resource.RLIMIT_DATA, (limit_mb << 20, limit_mb << 20))

    timeout_s = settings.motion_check_timeout_s
    with _ONE_AT_A_TIME:
        try:
            done = subprocess.run(
                [*COMMAND, str(clip)],
                capture_output=True,
                text=True,
                timeout=timeout_s,
                preexec_fn=preexec,
            )
        except subprocess.TimeoutExpired:
            return {"error": f"the check did not finish within {timeout_s:g} s"}
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return {"error": f"the check failed (exit status {done.returncode}): {last[:500]}"}
    return json.loads(done.stdout)
