"""A sweep run by `mimiclab serve` (embedded) survives serve's SIGKILL mid-sweep: started
again on the same home, its driver goes on from the database, every trial ends complete,
each trial has exactly one job, and each job logged every step exactly once (the one
interrupted resumed from its checkpoint)."""

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import httpx
import yaml
from sqlalchemy import func, select

from backend.db import Database
from backend.models import Job, Metric
from backend.testing import SYNTHETIC, Proc, free_port, processes_with_env, service_env, wait_for

MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
STEPS = 600
SWEEP = {
    "name": "chaos",
    "base": {"kind": "synthetic", "config": {**SYNTHETIC, "steps": STEPS}},
    "space": {"lr": [0.005, 0.01, 0.02]},
    "seeds": 2,
    "objective": {"metric": "loss", "mode": "last", "direction": "min"},
    "budget": {"concurrency": 2},
    "sampler": {"type": "grid"},
}


class Serve:
    def __init__(self, home: Path):
        self.port = free_port()
        self.env = service_env(home, None, None, port=self.port)
        home.mkdir(parents=True, exist_ok=True)
        self.proc = Proc([*MIMICLAB, "serve"], self.env, home / f"serve-{self.port}.log")
        self.url = f"http://127.0.0.1:{self.port}"
        wait_for(self.ready, 120, "mimiclab serve to be ready", every=0.2)
        out = subprocess.run([*MIMICLAB, "token", "create", "--name", "sweep"], env=self.env,
                             capture_output=True, text=True, check=True)  # fmt: skip
        self.token = token = out.stdout.strip().splitlines()[-1]
        self.http = httpx.Client(base_url=self.url, timeout=30,
                                 headers={"Authorization": f"Bearer {token}"})  # fmt: skip

    def ready(self) -> bool:
        try:
            return httpx.get(f"{self.url}/api/ready", timeout=5).status_code == 200
        except httpx.HTTPError:
            return False

    def sweep(self, sweep_id: int) -> dict:
        return self.http.get(f"/api/sweeps/{sweep_id}").json()

    def close(self) -> None:
        self.http.close()
        self.proc.stop(90)


def test_a_sweep_survives_serve_sigkill_with_each_trial_run_once(tmp_path):
    home = tmp_path / "home"
    db_url = f"sqlite:///{home / 'mimiclab.db'}"
    serve = Serve(home)
    try:
        path = tmp_path / "sweep.yaml"
        path.write_text(yaml.safe_dump(SWEEP))
        client = ["--url", serve.url, "--token", serve.token]
        out = subprocess.run([*MIMICLAB, "sweep", "submit", str(path), *client],
                             capture_output=True, text=True)  # fmt: skip
        assert out.returncode == 0, out.stderr
        found = re.match(r"sweep (\d+) submitted: 6 trials; jobs \[1, 2\] queued", out.stdout)
        assert found, out.stdout
        sweep_id = int(found.group(1))

        def midway():  # one trial done and another run past its first checkpoint
            s = serve.sweep(sweep_id)
            done = s["trials"].get("complete", 0) >= 1
            ids = [t["job_id"] for t in s["trial_list"] if t["state"] == "running"]
            jobs = [serve.http.get(f"/api/jobs/{i}").json() for i in ids]
            return done and any(j["state"] == "running" and j["checkpoint_step"] for j in jobs)

        wait_for(midway, 240, "a trial done and one checkpointed", every=0.2)
        os.kill(serve.proc.pid, signal.SIGKILL)
        serve.proc.popen.wait(90)
    finally:
        serve.close()
    again = Serve(home)
    try:
        try:
            final = wait_for(lambda: (s := again.sweep(sweep_id))["state"] == "finished" and s,
                             400, "the sweep to finish", every=0.5)  # fmt: skip
        except TimeoutError:
            raise AssertionError(f"{again.sweep(sweep_id)}\n{again.proc.tail(60)}") from None
        assert final["trials"] == {"complete": 6}
        trials = final["trial_list"]
        assert [t["number"] for t in trials] == list(range(6))
        job_ids = [t["job_id"] for t in trials]
        assert len(set(job_ids)) == 6
        events = {i: [e["type"] for e in again.http.get(f"/api/jobs/{i}").json()["events"]]
                  for i in job_ids}  # fmt: skip
        assert any("requeued" in types for types in events.values()), events
        show = [*MIMICLAB, "sweep", "show", str(sweep_id), "--url", again.url]
        shown = subprocess.run([*show, "--token", again.token], capture_output=True, text=True)
        assert shown.returncode == 0 and "finished" in shown.stdout
        assert shown.stdout.count(" complete ") == 6, shown.stdout
    finally:
        again.close()
    db = Database(db_url)
    try:
        with db.read_session() as s:
            assert s.scalar(select(func.count(Job.id))) == 6  # no trial got a second job
            for job_id in job_ids:
                steps = list(
                    s.scalars(
                        select(Metric.step)
                        .where(Metric.job_id == job_id, Metric.name == "loss")
                        .order_by(Metric.step)
                    )
                )
                assert steps == list(range(1, STEPS + 1)), job_id  # fmt: skip
    finally:
        db.dispose()
    assert not processes_with_env(f"MIMICLAB_HOME={home}"), "a process outlived serve"
