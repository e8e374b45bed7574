"""Orphans of a home are found by their dead owner and ended, a run that ignores SIGTERM
included; the processes of a living owner or of another home are left alone (real processes)."""

import os
import signal
import subprocess
import sys

import pytest

from backend.ownership import (
    HOME_VAR,
    SERVE_PID,
    WORKER_PID,
    identity,
    is_worker_process,
    orphans,
    reap_orphans,
)
from backend.testing import wait_for

STUBBORN = "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(600)"


def dead_identity() -> str:
    """The identity of a process that has exited."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    marker = identity(p.pid)
    p.wait()
    assert marker and identity(p.pid) is None
    return marker


@pytest.fixture
def started():
    procs = []

    def start(env: dict, code: str = STUBBORN) -> subprocess.Popen:
        base = {k: v for k, v in os.environ.items() if not k.startswith("MIMICLAB_")}
        p = subprocess.Popen(
            [sys.executable, "-c", code], env={**base, **env}, start_new_session=True
        )
        procs.append(p)
        wait_for(lambda: os.path.exists(f"/proc/{p.pid}/environ"), 10, "the process")
        return p

    yield start
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_a_run_of_a_dead_worker_is_killed_after_the_grace(tmp_path, started):
    home = tmp_path / "home"
    me = identity(os.getpid())
    stuck = started({HOME_VAR: str(home), WORKER_PID: dead_identity(), SERVE_PID: me})
    supervised = started({HOME_VAR: str(home), WORKER_PID: me})  # its worker lives
    other_home = started({HOME_VAR: str(tmp_path / "other"), WORKER_PID: dead_identity()})
    assert orphans(home) == ([], [stuck.pid])
    assert reap_orphans(home, grace_s=0.5) == [stuck.pid]
    assert stuck.wait(10) == -signal.SIGKILL  # it ignored SIGTERM; the group was killed
    assert supervised.poll() is None and other_home.poll() is None


def test_a_worker_of_a_dead_serve_is_an_orphan_and_gets_its_grace(tmp_path, started):
    home = tmp_path / "home"
    polite = "import signal, sys, time\nsignal.signal(signal.SIGTERM, lambda *a: sys.exit(0))\n"
    polite += "time.sleep(600)"
    worker = started({HOME_VAR: str(home), SERVE_PID: dead_identity()}, polite)
    assert orphans(home) == ([worker.pid], [])
    wait_for(lambda: catches_sigterm(worker.pid), 30, "the handler to be installed")
    worker.send_signal(signal.SIGTERM)  # (what PR_SET_PDEATHSIG delivers when serve dies)
    reap_orphans(home, grace_s=30)
    assert worker.wait(10) == 0  # it exited on its own within the grace


def test_worker_liveness_is_by_command_line_and_not_a_zombie(started):
    assert not is_worker_process(dead_identity_pid())
    assert not is_worker_process(os.getpid())  # pytest is no worker
    p = started({}, "import sys, time; time.sleep(600)  # -m worker")
    assert not is_worker_process(p.pid)  # only an argument "worker" counts


def catches_sigterm(pid: int) -> bool:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


def dead_identity_pid() -> int:
    return int(dead_identity().split(":")[0])
