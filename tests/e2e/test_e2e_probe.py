"""The adversarial probe's three high cases, reproduced against real servers: slow
bodies lock nobody out, a fresh database never takes over an old run, and a diverged run's
result neither wedges the worker nor keeps the next job waiting."""

import hashlib
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

from backend.testing import Proc, free_port, service_env, wait_for

MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
TERMINAL = {"succeeded", "failed", "cancelled"}
SMALL = {"steps": 120, "work": 5, "checkpoint_every": 40, "rows": 64, "dim": 8, "batch": 16}


class Serve:
    """`mimiclab serve` (embedded) on a home, with a token; restartable on the same home."""

    def __init__(self, home: Path, **knobs):
        self.home, self.port = home, free_port()
        self.env = service_env(home, None, None, port=self.port, **knobs)
        home.mkdir(parents=True, exist_ok=True)
        self.proc = Proc([*MIMICLAB, "serve"], self.env, home / f"serve-{self.port}.log")
        self.url = f"http://127.0.0.1:{self.port}"
        wait_for(self._ready, 120, "mimiclab serve to be ready", every=0.2)
        out = subprocess.run(
            [*MIMICLAB, "token", "create", "--name", "probe"],
            env=self.env,
            capture_output=True,
            text=True,
            check=True,
        )
        self.token = out.stdout.strip().splitlines()[-1]
        self.http = httpx.Client(
            base_url=self.url, headers={"Authorization": f"Bearer {self.token}"}, timeout=60
        )

    def _ready(self) -> bool:
        try:
            return httpx.get(f"{self.url}/api/ready", timeout=5).status_code == 200
        except httpx.HTTPError:
            return False

    def submit(self, config: dict) -> dict:
        r = self.http.post("/api/jobs", json={"kind": "synthetic", "config": config})
        assert r.status_code == 201, r.text
        return r.json()

    def wait(self, job_id: int) -> dict:
        try:
            return wait_for(
                lambda: (
                    (j := self.http.get(f"/api/jobs/{job_id}").json())["state"] in TERMINAL and j
                ),
                180,
                f"job {job_id} to end",
                every=0.2,
            )
        except TimeoutError:
            raise AssertionError(self.proc.tail(80)) from None

    def close(self) -> None:
        self.http.close()
        self.proc.stop(90)


class SlowBody:
    """A connection that promises a 100 kB JSON body and sends one byte now and then."""

    def __init__(self, port: int, token: str | None):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=30)
        auth = f"Authorization: Bearer {token}\r\n" if token else ""
        head = (
            f"POST /api/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n{auth}"
            "Content-Type: application/json\r\nContent-Length: 100000\r\n\r\n{"
        )
        self.sock.sendall(head.encode())
        self.answer = b""

    def trickle(self) -> None:
        try:
            self.sock.sendall(b" ")
        except OSError:
            pass  # answered and closed: nothing more to send

    def status(self) -> int | None:
        """The status line's code once the server has answered (None before)."""
        self.sock.settimeout(0.05)
        try:
            while chunk := self.sock.recv(4096):
                self.answer += chunk
        except (TimeoutError, BlockingIOError, OSError):
            pass
        if not self.answer.startswith(b"HTTP/1.1 "):
            return None
        return int(self.answer.split(b" ", 2)[1])


def test_slow_bodies_hold_no_place_of_the_gate(tmp_path):
    # 16 places, a short wait for one: a gate held by slow bodies would answer 503 at once
    srv = Serve(tmp_path, api_max_inflight=16, api_queue_timeout_s=2, api_body_timeout_s=4)
    stop = threading.Event()
    try:
        strangers = [SlowBody(srv.port, None) for _ in range(16)]
        members = [SlowBody(srv.port, srv.token) for _ in range(16)]

        def trickle() -> None:
            while not stop.is_set():
                for c in strangers + members:
                    c.trickle()
                stop.wait(0.5)

        threading.Thread(target=trickle, daemon=True).start()
        statuses = []
        for _ in range(10):  # about 6 s: longer than the body deadline and the gate's wait
            statuses.append(srv.http.get("/api/jobs").status_code)
            time.sleep(0.5)
        assert statuses == [200] * 10
        # without a token: 401 from the headers alone, before the body
        assert [c.status() for c in strangers] == [401] * 16
        # with one: the body's deadline ends them (408), and none was served
        wait_for(lambda: all(c.status() for c in members), 30, "the body deadline")
        assert [c.status() for c in members] == [408] * 16
        assert srv.http.get("/api/jobs").json()["items"] == []
    finally:
        stop.set()
        srv.close()


def _tree_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            h.update(str(path.relative_to(folder)).encode() + path.read_bytes())
    return h.hexdigest()


def test_a_fresh_database_never_takes_over_an_old_run(tmp_path):
    srv = Serve(tmp_path)
    try:
        old = srv.submit(SMALL)
        assert srv.wait(old["id"])["state"] == "succeeded"
    finally:
        srv.close()
    runs = tmp_path / "runs"
    old_dir = runs / old["run_name"]
    before = _tree_digest(old_dir)
    (tmp_path / "mimiclab.db").unlink()  # the database is lost; runs/ is kept
    srv = Serve(tmp_path)
    try:
        new = srv.submit({**SMALL, "steps": 200, "seed": 1})
        assert new["id"] == old["id"]  # a fresh database numbers jobs from 1 again
        assert new["run_name"] != old["run_name"]
        job = srv.wait(new["id"])
        assert job["state"] == "succeeded", job
        assert job["result"]["steps"] == 200
        assert "resumed" not in [e["type"] for e in job["events"]]
        names = srv.http.get(f"/api/jobs/{new['id']}/metric-names").json()
        loss = next(n for n in names if n["name"] == "loss")
        assert (loss["count"], loss["last_step"]) == (200, 200)  # its own rows, each once
    finally:
        srv.close()
    assert _tree_digest(old_dir) == before  # the old run untouched


def test_a_non_finite_result_is_stored_flagged_and_the_next_job_runs(redis_pg_stack):
    """SGD at lr 1 diverges: result.json holds NaN, which PostgreSQL's JSON refuses; it is
    stored as null with a flag, and the job after it runs (it waited 9 min before)."""
    stack = redis_pg_stack
    stack.start_worker()
    diverging = {"steps": 100, "work": 20, "lr": 1.0, "rows": 64, "dim": 64, "batch": 64}
    diverged = stack.submit("synthetic", {**diverging, "checkpoint_every": 50})
    after = stack.submit("synthetic", {**SMALL, "steps": 10})
    job = stack.wait_state(diverged, TERMINAL, timeout=120)
    assert job["state"] == "succeeded", job
    assert job["result"] == {"steps": 100, "loss": None, "non_finite": ["loss"]}
    assert stack.wait_state(after, TERMINAL, timeout=120)["state"] == "succeeded"
