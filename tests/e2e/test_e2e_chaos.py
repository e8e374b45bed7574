"""Faults with real processes: `mimiclab serve` stopped by SIGTERM or SIGKILL
mid-run and started again, its worker killed with -9, PostgreSQL restarted mid-job. No job
fails: each resumes from its checkpoint, succeeds, and has every metric step exactly once;
nothing of a stopped service stays behind; readiness is false while the worker is gone."""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

import httpx
import pytest
from sqlalchemy import select

from backend.db import Database
from backend.models import Job, Metric
from backend.testing import (
    REDIS_URL,
    SYNTHETIC,
    Proc,
    free_port,
    processes_with_env,
    service_env,
    wait_for,
)

MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
STEPS = 3000  # ~10 s of work after the first checkpoint at step 50
TERMINAL = {"succeeded", "failed", "cancelled"}
MEMORY_MB = 3000


class Serve:
    """`mimiclab serve` (embedded) on a home; restartable on the same home."""

    def __init__(self, home: Path):
        self.home, self.port = home, free_port()
        env = service_env(home, None, None, port=self.port)
        self.env = {**env, "MIMICLAB_RUN_MEMORY_LIMIT_MB": str(MEMORY_MB)}
        home.mkdir(parents=True, exist_ok=True)
        self.proc = Proc([*MIMICLAB, "serve"], self.env, home / f"serve-{self.port}.log")
        self.url = f"http://127.0.0.1:{self.port}"
        wait_for(self.ready, 120, "mimiclab serve to be ready", every=0.2)
        out = subprocess.run(
            [*MIMICLAB, "token", "create", "--name", "chaos"],
            env=self.env,
            capture_output=True,
            text=True,
            check=True,
        )
        auth = {"Authorization": f"Bearer {out.stdout.strip().splitlines()[-1]}"}
        self.http = httpx.Client(base_url=self.url, headers=auth, timeout=30)

    def ready(self) -> bool:
        try:
            return httpx.get(f"{self.url}/api/ready", timeout=5).status_code == 200
        except httpx.HTTPError:
            return False

    def submit(self, config: dict) -> int:
        r = self.http.post("/api/jobs", json={"kind": "synthetic", "config": config})
        assert r.status_code == 201, r.text
        return r.json()["id"]

    def job(self, job_id: int) -> dict:
        return self.http.get(f"/api/jobs/{job_id}").json()

    def wait(self, job_id: int, timeout: float = 240) -> dict:
        try:
            return wait_for(
                lambda: (j := self.job(job_id))["state"] in TERMINAL and j,
                timeout,
                f"job {job_id} to end",
                every=0.2,
            )
        except TimeoutError:
            raise AssertionError(f"{self.job(job_id)}\n{self.proc.tail(80)}") from None

    def wait_checkpoint(self, job_id: int) -> None:
        wait_for(lambda: self.job(job_id)["checkpoint_step"], 120, "a first checkpoint")

    def close(self) -> None:
        self.http.close()
        self.proc.stop(90)


def leftovers(home: Path) -> list[int]:
    return processes_with_env(f"MIMICLAB_HOME={home}")


def loss_steps(db_url: str, job_id: int) -> list[int]:
    db = Database(db_url)
    try:
        with db.read_session() as s:
            return list(
                s.scalars(
                    select(Metric.step)
                    .where(Metric.job_id == job_id, Metric.name == "loss")
                    .order_by(Metric.step)
                )
            )
    finally:
        db.dispose()


def run_pid(db_url: str, job_id: int) -> int:
    db = Database(db_url)
    try:
        with db.read_session() as s:
            return s.get(Job, job_id).pid
    finally:
        db.dispose()


def assert_resumed_once(job: dict, steps: list[int]) -> None:
    assert job["state"] == "succeeded", job
    assert steps == list(range(1, STEPS + 1))
    types = [e["type"] for e in job["events"]]
    assert "failed" not in types and "requeued" in types, types
    resumed = [e for e in job["events"] if e["type"] == "resumed"]
    assert resumed and resumed[-1]["attempt"] == job["attempts"] >= 2


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_serve_stopped_mid_run_and_restarted_loses_no_job(tmp_path, sig):
    home = tmp_path / "home"
    db_url = f"sqlite:///{home / 'mimiclab.db'}"
    serve = Serve(home)
    try:
        job_id = serve.submit({**SYNTHETIC, "steps": STEPS})
        serve.wait_checkpoint(job_id)
        limits = Path(f"/proc/{run_pid(db_url, job_id)}/limits").read_text()
        assert f"Max data size             {MEMORY_MB << 20}" in limits  # the run's memory cap
        os.kill(serve.proc.pid, sig)
        serve.proc.popen.wait(90)
    finally:
        serve.close()
    if sig == signal.SIGTERM:
        assert serve.proc.popen.returncode == 128 + signal.SIGTERM
        assert not leftovers(home), "a process outlived serve"
    again = Serve(home)  # after SIGKILL: ends what the old one left, then takes the job back
    try:
        job = again.wait(job_id)
        assert_resumed_once(job, loss_steps(db_url, job_id))
    finally:
        again.close()
    assert again.proc.popen.returncode == 128 + signal.SIGTERM
    assert not leftovers(home), "a process outlived serve"


def test_killed_worker_is_restarted_and_readiness_tells_the_truth(tmp_path):
    home = tmp_path / "home"
    serve = Serve(home)
    try:
        job_id = serve.submit({**SYNTHETIC, "steps": STEPS})
        serve.wait_checkpoint(job_id)
        (worker,) = serve.http.get("/api/workers").json()
        assert worker["state"] == "online" and worker["running_jobs"] == [job_id]
        os.kill(worker["pid"], signal.SIGKILL)
        down = wait_for(
            lambda: (r := httpx.get(f"{serve.url}/api/ready", timeout=5)).status_code == 503 and r,
            60,
            "readiness to report the dead worker",
            every=0.05,
        )
        assert down.json()["worker"].startswith(("down", "starting")), down.json()
        job = serve.wait(job_id)
        assert_resumed_once(job, loss_steps(f"sqlite:///{home / 'mimiclab.db'}", job_id))
        wait_for(serve.ready, 60, "readiness to come back")
        workers = {w["pid"]: w for w in serve.http.get("/api/workers").json()}
        assert workers[worker["pid"]]["state"] == "offline"
        assert [w["state"] for p, w in workers.items() if p != worker["pid"]] == ["online"]
        requeued = [e for e in job["events"] if e["type"] == "requeued"]
        assert f"process {worker['pid']} ended" in requeued[0]["message"]
    finally:
        serve.close()
    assert not leftovers(home)


class OwnPostgres:
    """A PostgreSQL server of this test on its own port (the shared one is never touched)."""

    BIN = Path("/usr/lib/postgresql/15/bin")

    def __init__(self):
        # not under pytest's tmp_path: the server's user must be able to reach its folder
        self.root = Path(tempfile.mkdtemp(prefix="mimiclab-pg-"))
        os.chmod(self.root, 0o777)
        self.port, self.dir = free_port(), self.root / "pgdata"
        self.run("initdb", "-D", str(self.dir), "--auth=trust", "-U", "postgres")
        self.url = f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def run(self, tool: str, *args: str) -> None:
        cmd = [str(self.BIN / tool), *args]
        if os.geteuid() == 0:  # the server refuses to run as root
            cmd = ["runuser", "-u", "postgres", "--", *cmd]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)

    def start(self) -> None:
        opts = f"-p {self.port} -c listen_addresses=127.0.0.1 -k {self.dir}"
        self.run(
            "pg_ctl", "-D", str(self.dir), "-o", opts, "-w", "-l", str(self.dir / "log"), "start"
        )

    def stop(self) -> None:
        self.run("pg_ctl", "-D", str(self.dir), "-m", "fast", "-w", "stop")


@pytest.fixture
def own_postgres():
    if not OwnPostgres.BIN.exists() or shutil.which("runuser") is None:
        pytest.skip("needs PostgreSQL 15's server binaries and runuser")
    server = OwnPostgres()
    server.start()
    yield server
    try:
        server.stop()
    except subprocess.CalledProcessError:
        pass
    shutil.rmtree(server.root, ignore_errors=True)


def test_job_survives_a_postgres_restart(own_postgres, tmp_path, request):
    make_stack = request.getfixturevalue("stack_factory")
    queue = f"mimiclab-chaos-{uuid.uuid4().hex[:8]}"
    stack = make_stack(tmp_path, own_postgres.url, f"{REDIS_URL}/12", queue)
    try:
        stack.start_worker()
        job_id = stack.submit("synthetic", {**SYNTHETIC, "steps": STEPS})
        stack.wait_checkpoint(job_id)
        own_postgres.stop()
        own_postgres.start()
        job = stack.wait_state(job_id, TERMINAL, 240)
        assert job["state"] == "succeeded", job
        assert job["attempts"] == 1  # the run went on through the outage; nothing restarted
        assert "database unavailable" in stack.workers[0].log.read_text()  # it did see it
        assert loss_steps(own_postgres.url, job_id) == list(range(1, STEPS + 1))
    finally:
        stack.close()
