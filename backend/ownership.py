"""Which processes belong to whom: `serve`, its worker, and the runs they start.

Ownership lives in the environment, which every child inherits: `serve` puts its identity
(pid and start time, so a reused pid is not mistaken for it) in MIMICLAB_SERVE_PID, a worker
its own in MIMICLAB_WORKER_PID, both the home in MIMICLAB_HOME. (A process's own marker is
not visible in its /proc environ, only its children's.) A process of a home whose named
owner is gone is an orphan: nothing would ever stop it. The next `serve` or worker of the home
ends it, and `serve` ends what its worker left when it stops.
"""

import os
import signal
import time
from pathlib import Path

HOME_VAR, WORKER_PID, SERVE_PID = "MIMICLAB_HOME", "MIMICLAB_WORKER_PID", "MIMICLAB_SERVE_PID"


def _stat(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command name (state first)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def identity(pid: int) -> str | None:
    """ "pid:start time" of a live process, None if it is gone (or a zombie)."""
    fields = _stat(pid)
    if fields is None or fields[0] == "Z":
        return None
    return f"{pid}:{fields[19]}"  # starttime, field 22 of stat


def mark_owner(var: str, home: Path) -> None:
    """In this process's environment (what it starts inherits it): it owns its children."""
    os.environ[var] = identity(os.getpid()) or str(os.getpid())
    os.environ[HOME_VAR] = str(home)


def _alive_owner(marker: str) -> bool:
    pid = marker.split(":", 1)[0]
    return pid.isdigit() and identity(int(pid)) == marker


def _environ(pid: int) -> dict[str, str]:
    try:
        raw = Path(f"/proc/{pid}/environ").read_bytes()
    except OSError:
        return {}
    pairs = (entry.split(b"=", 1) for entry in raw.split(b"\0") if b"=" in entry)
    return {k.decode(errors="replace"): v.decode(errors="replace") for k, v in pairs}


def is_worker_process(pid: int) -> bool:
    """Whether pid is a live MimicLab worker (`python -m worker` or `mimiclab worker`)."""
    if identity(pid) is None:
        return False
    try:
        args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return b"worker" in args


def orphans(home: Path) -> tuple[list[int], list[int]]:
    """Processes of this home whose owner is gone: (workers whose `serve` is gone, the rest:
    runs, clip renders, pool processes whose worker or `serve` is gone)."""
    workers, rest = [], []
    me = os.getpid()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == me:
            continue
        env = _environ(int(entry.name))
        if env.get(HOME_VAR) != str(home):
            continue
        serve, worker = env.get(SERVE_PID), env.get(WORKER_PID)
        if worker is None and serve is not None:  # the worker `serve` started
            if not _alive_owner(serve):
                workers.append(int(entry.name))
        elif worker is not None and not all(_alive_owner(m) for m in (serve, worker) if m):
            rest.append(int(entry.name))
    return workers, rest


def reap_orphans(home: Path, grace_s: float) -> list[int]:
    """End every orphan of this home. Each got SIGTERM from the kernel when its parent died
    (PR_SET_PDEATHSIG): an orphaned worker is stopping its runs with a checkpoint and
    re-queueing their jobs, a run whose worker died is checkpointing. They get grace_s to
    finish; whatever remains then (a run that ignores SIGTERM, say) is killed with its
    process group. Returns the pids found."""
    workers, rest = orphans(home)
    found = workers + rest
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline and any(identity(p) for p in found):
        time.sleep(0.2)
    workers, rest = orphans(home)
    for pid in workers + rest:
        if _group_leader(pid):
            _signal_group(pid, signal.SIGKILL)
        else:
            _signal(pid, signal.SIGKILL)
    return sorted(set(found + workers + rest))


def _group_leader(pid: int) -> bool:
    try:
        return os.getpgid(pid) == pid
    except OSError:
        return False


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass
