"""Helpers for the service's tests and benchmarks: throwaway PostgreSQL and Redis servers,
databases on them, worker and server subprocesses, and polling. Real parts only: nothing here
fakes a database, broker or simulator."""

import atexit
import json
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import psycopg

from backend.throwaway_servers import PostgresServer, RedisServer
from backend.throwaway_servers import free_port as free_port  # the tests import it from here

# a synthetic job of a few seconds (about 3.5 ms a step here) that checkpoints every 50 steps
SYNTHETIC = {"steps": 1000, "work": 50, "checkpoint_every": 50, "rows": 256, "dim": 8, "batch": 16}
_session: dict[type, PostgresServer | RedisServer] = {}
_session_lock = threading.Lock()


def _session_server(kind: type[PostgresServer] | type[RedisServer]) -> PostgresServer | RedisServer:
    """One server of a kind per process, started on first use and closed at exit (only by the
    process that started it: a forked child exiting must not stop its parent's servers)."""
    with _session_lock:
        if kind not in _session:
            server = kind()
            server.start()
            owner = os.getpid()
            atexit.register(lambda: os.getpid() == owner and server.close())
            _session[kind] = server
        return _session[kind]


def pg_url() -> str:
    """The tests' PostgreSQL, a server on which they may create databases: MIMICLAB_TEST_PG,
    else a throwaway server of this process. Never the machine's own unless the variable
    names it."""
    return os.environ.get("MIMICLAB_TEST_PG") or _session_server(PostgresServer).url


def redis_url() -> str:
    """The tests' Redis (no database number): MIMICLAB_TEST_REDIS, else a throwaway server."""
    return os.environ.get("MIMICLAB_TEST_REDIS") or _session_server(RedisServer).url


def session_servers() -> list[str]:
    """The servers this process's tests were given, one line each (for pytest's summary)."""
    names = ("MIMICLAB_TEST_PG", "MIMICLAB_TEST_REDIS")
    lines = [f"{name}: {os.environ[name]}" for name in names if os.environ.get(name)]
    for server in _session.values():
        lines.append(f"throwaway {type(server).__name__}: 127.0.0.1:{server.port} ({server.root})")
    return lines


def __getattr__(name: str) -> str:
    # PG_URL and REDIS_URL stay importable names (tests and bench/ import them) but are
    # resolved on first use, so importing this module starts no server
    if name == "PG_URL":
        return pg_url()
    if name == "REDIS_URL":
        return redis_url()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@contextmanager
def pg_database() -> Iterator[str]:
    """A fresh database on the tests' PostgreSQL server, dropped afterwards."""
    name = f"mimiclab_{os.getpid()}_{uuid.uuid4().hex[:8]}"
    server = pg_url()
    admin = server.replace("postgresql+psycopg://", "postgresql://")
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield server.rsplit("/", 1)[0] + f"/{name}"
    finally:
        with psycopg.connect(admin, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def wait_for(cond: Callable[[], Any], timeout: float, what: str, every: float = 0.05) -> Any:
    """Poll cond() until it returns something truthy; fail with `what` after timeout."""
    deadline = time.monotonic() + timeout
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(every)


def service_env(home: Path, database_url: str | None, broker_url: str | None, **knobs) -> dict:
    """Environment of a worker or server: fast polling so tests and benchmarks are quick."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("MIMICLAB_")}
    env.pop("DATABASE_URL", None)
    env.pop("BROKER_URL", None)
    env["MIMICLAB_HOME"] = str(home)
    if database_url:
        env["DATABASE_URL"] = database_url
    if broker_url:
        env["BROKER_URL"] = broker_url
    defaults = {
        "poll_interval_s": 0.1,
        "heartbeat_stale_s": 6,
        "reconcile_interval_s": 0.5,
        "requeue_grace_s": 1,
        "cancel_grace_s": 15,
    }
    for key, value in {**defaults, **knobs}.items():
        env[f"MIMICLAB_{key.upper()}"] = str(value)
    return env


class Proc:
    """A child process in its own session, stopped (with its group) by stop()/kill()."""

    def __init__(self, args: list[str], env: dict, log: Path):
        self.log = log
        self._log_file = log.open("ab")
        self.popen = subprocess.Popen(
            args, env=env, stdout=self._log_file, stderr=subprocess.STDOUT, start_new_session=True
        )

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, timeout: float = 30) -> None:
        if self.alive():
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        self._log_file.close()

    def kill(self) -> None:
        """SIGKILL to the whole group: the process and every child it forked."""
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.popen.wait()

    def tail(self, n: int = 40) -> str:
        return "\n".join(self.log.read_text(errors="replace").splitlines()[-n:])


def start_worker(env: dict, log: Path) -> Proc:
    return Proc([sys.executable, "-m", "worker"], env, log)


def processes_with_env(entry_text: str) -> list[int]:
    """Pids with an environment entry equal to entry_text ("KEY=value")."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            env = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if entry_text.encode() in env:
            found.append(int(entry.name))
    return found


def processes_mentioning(text: str) -> list[int]:
    """Pids whose command line contains text (to prove a run left nothing behind)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if text.encode() in cmd:
            found.append(int(entry.name))
    return found


class SseFollower(threading.Thread):
    """A client reading a job's live stream in a thread, until the server ends it or close()
    (which it notices at the next line: have the server send keep-alives often)."""

    def __init__(self, url: str, token: str, job_id: int, **request):
        super().__init__(daemon=True)
        self.url = f"{url}/api/jobs/{job_id}/metrics/stream"
        self.headers = {"Authorization": f"Bearer {token}", **request.pop("headers", {})}
        self.params = request.pop("params", None)
        self.events: list[tuple[str, dict]] = []
        self.status: int | None = None
        self.retry_after: str | None = None
        self.opened, self.ended = threading.Event(), threading.Event()
        self.stopping = self.cut = False
        self.start()

    def run(self) -> None:
        try:
            with httpx.Client(timeout=httpx.Timeout(10, read=60)) as client:
                with client.stream("GET", self.url, headers=self.headers, params=self.params) as r:
                    self.status, self.retry_after = r.status_code, r.headers.get("retry-after")
                    self.opened.set()
                    kind, data = "message", None
                    for line in r.iter_lines():
                        if self.stopping:
                            return
                        if line == "" and data is not None:
                            self.events.append((kind, json.loads(data)))
                            kind, data = "message", None
                        elif line.startswith("event:"):
                            kind = line[6:].strip()
                        elif line.startswith("data:"):
                            data = line[5:].strip()
        except httpx.RemoteProtocolError:
            self.cut = True  # cut off mid-stream (a server shutting down), not ended
        finally:
            self.opened.set()
            self.ended.set()

    def steps(self) -> list[int]:
        return [d["step"] for kind, d in self.events if kind == "metric"]

    def kinds(self) -> list[str]:
        return [kind for kind, _ in self.events]

    def close(self) -> None:
        self.stopping = True
        self.join(30)
