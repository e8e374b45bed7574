"""PostgreSQL and Redis servers of the tests' own: started from the installed binaries on free
loopback ports, in throwaway folders, never the machine's services (backend/testing.py)."""

import ctypes
import os
import pwd
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import psycopg
import redis

PG_HINT = "apt-get install postgresql, or set MIMICLAB_TEST_PG to a server's URL"
REDIS_HINT = "apt-get install redis-server, or set MIMICLAB_TEST_REDIS to a server's URL"
_PR_SET_PDEATHSIG = 1  # prctl option: the kernel signals the child when its parent thread ends


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def postgres_bin() -> Path | None:
    """The folder of PostgreSQL's server programs: initdb on PATH (followed through links),
    else Debian's newest /usr/lib/postgresql/N/bin, which is not on PATH."""
    if found := shutil.which("initdb"):
        return Path(found).resolve().parent
    found = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"), key=lambda p: int(p.parts[4]))
    return found[-1].parent if found else None


def _child_setup(user: pwd.struct_passwd | None, death_signal: int | None) -> Callable[[], None]:
    """Runs in the forked child before exec: drop root for the user, then ask for death_signal
    when this (parent) thread ends. In this order because a change of user clears the request."""

    def setup() -> None:
        if user is not None:
            os.setgroups([])
            os.setgid(user.pw_gid)
            os.setuid(user.pw_uid)
        if death_signal is not None:
            ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, int(death_signal))

    return setup


class _Server:
    """A server process of the tests in a folder of its own on a free loopback port. Its own
    session, so a Ctrl-C at the terminal reaches pytest's teardown first; started from the
    main thread it also ends when this process does, even by SIGKILL (a parent-death signal)."""

    stop_signal = signal.SIGTERM

    def __init__(self, prefix: str, user: pwd.struct_passwd | None = None):
        self.user = user
        self.root = Path(tempfile.mkdtemp(prefix=prefix))
        if user is not None:  # the server's user must own its folder
            os.chown(self.root, user.pw_uid, user.pw_gid)
        self.port = free_port()
        self.proc: subprocess.Popen | None = None

    def command(self) -> list[str]:
        raise NotImplementedError

    def answers(self) -> bool:
        raise NotImplementedError

    def start(self) -> None:
        main = threading.current_thread() is threading.main_thread()
        with (self.root / "server.log").open("ab") as log:
            self.proc = subprocess.Popen(
                self.command(),
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=self.root,
                start_new_session=True,
                preexec_fn=_child_setup(self.user, self.stop_signal if main else None),
            )
        deadline = time.monotonic() + 60
        while not self.answers():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise RuntimeError(f"{self.command()[0]} did not start:\n{self.log_tail()}")
            time.sleep(0.05)

    def log_tail(self, n: int = 20) -> str:
        path = self.root / "server.log"
        lines = path.read_text(errors="replace").splitlines() if path.exists() else []
        return "\n".join(lines[-n:])

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(self.stop_signal)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def crash(self) -> None:
        """SIGKILL: the server loses whatever it held in memory."""
        self.proc.kill()
        self.proc.wait()

    def close(self) -> None:
        self.stop()
        shutil.rmtree(self.root, ignore_errors=True)


class PostgresServer(_Server):
    """A PostgreSQL cluster made by initdb: trust auth, superuser `postgres`, its socket in its
    own folder, no fsync (nothing of it outlives the tests). As root it runs as the `postgres`
    user, since the server refuses to run as root."""

    stop_signal = signal.SIGINT  # "fast" shutdown: ends open sessions instead of waiting for them

    def __init__(self):
        bin_dir = postgres_bin()
        if bin_dir is None:
            raise RuntimeError(f"PostgreSQL's initdb and postgres are not installed: {PG_HINT}")
        self.bin, user = bin_dir, None
        if os.geteuid() == 0:
            try:
                user = pwd.getpwnam("postgres")
            except KeyError:
                raise RuntimeError(
                    "running as root, and no user `postgres` to run PostgreSQL as "
                    f"(the server refuses root): {PG_HINT}"
                ) from None
        super().__init__("mimiclab-test-pg-", user)
        self.data = self.root / "data"
        self.url = f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"
        initdb = [str(self.bin / "initdb"), "-D", str(self.data), "--auth=trust", "-U", "postgres"]
        initdb += ["--encoding=UTF8", "--locale=C", "--no-sync"]
        setup = _child_setup(self.user, None)
        done = subprocess.run(
            initdb, capture_output=True, text=True, cwd=self.root, preexec_fn=setup
        )
        if done.returncode != 0:
            self.close()
            raise RuntimeError(f"initdb failed ({done.returncode}): {done.stderr.strip()}")

    def command(self) -> list[str]:
        args = [str(self.bin / "postgres"), "-D", str(self.data), "-p", str(self.port)]
        args += ["-k", str(self.root), "-c", "listen_addresses=127.0.0.1"]
        return args + ["-c", "fsync=off", "-c", "synchronous_commit=off"]

    def answers(self) -> bool:
        try:
            psycopg.connect(self.url.replace("+psycopg", ""), connect_timeout=2).close()
            return True
        except psycopg.OperationalError:
            return False


class RedisServer(_Server):
    """A redis-server without persistence (a restart loses everything it held)."""

    def __init__(self):
        if shutil.which("redis-server") is None:
            raise RuntimeError(f"redis-server is not installed: {REDIS_HINT}")
        super().__init__("mimiclab-test-redis-")
        self.url = f"redis://127.0.0.1:{self.port}"

    def command(self) -> list[str]:
        args = ["redis-server", "--port", str(self.port), "--bind", "127.0.0.1"]
        return args + ["--save", "", "--appendonly", "no", "--dir", str(self.root)]

    def answers(self) -> bool:
        try:
            return redis.Redis.from_url(self.url, socket_timeout=2).ping()
        except redis.ConnectionError:
            return False
