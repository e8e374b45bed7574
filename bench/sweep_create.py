"""A 1,000-trial sweep created and its first trials queued (goal: under 1 s).

Prints, on embedded (SQLite + filesystem transport) and, with --pg, PostgreSQL + Redis:
1. POST /api/sweeps of a 1,000-trial random sweep over three fields × 3 seeds with
   concurrency 16: the response comes after the sweep is stored and its first 16 trials are
   jobs with their messages sent (p50 / max of --repeat runs, each on a fresh database);
   the same for TPE; and the peer: the same 16 jobs sent as 16 POST /api/jobs;
2. one driver step late in a TPE sweep (--done trials finished): recording the finished
   ones and drawing and queuing the next 16 (TPE reads every finished trial).
Run: .venv/bin/python bench/sweep_create.py [--repeat 5] [--done 900] [--pg]
"""

import argparse
import math
import statistics
import tempfile
import time
import uuid
import warnings
from pathlib import Path

warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")

import numpy as np  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402
from sqlalchemy import update  # noqa: E402

from backend import lifecycle  # noqa: E402
from backend.app import create_app  # noqa: E402
from backend.auth import create_token  # noqa: E402
from backend.db import Database  # noqa: E402
from backend.models import Job, SweepTrial, utcnow  # noqa: E402
from backend.queue import JobQueue  # noqa: E402
from backend.settings import Settings  # noqa: E402
from backend.sweeps import SweepDriver  # noqa: E402
from backend.testing import REDIS_URL, pg_database  # noqa: E402

CONCURRENCY = 16


def sweep(sampler: str) -> dict:
    return {
        "name": f"bench {sampler}",
        "base": {"kind": "synthetic", "config": {"steps": 100}},
        "space": {
            "lr": {"low": 1e-4, "high": 0.5, "log": True},
            "batch": {"low": 8, "high": 256, "integer": True},
            "work": [10, 20, 50],
        },
        "seeds": 3,
        "objective": {"metric": "loss", "mode": "last", "direction": "min"},
        "budget": {"trials": 1000, "concurrency": CONCURRENCY},
        "sampler": {"type": sampler, "seed": 1},
        "pruner": {"type": "median"},
    }


class Service:
    def __init__(self, home: Path, pg_url: str | None):
        home.mkdir(parents=True, exist_ok=True)
        if pg_url:
            self.settings = Settings(home=home, database_url=pg_url, broker_url=f"{REDIS_URL}/12",
                                     queue=f"mimiclab-bench-{uuid.uuid4().hex[:8]}",
                                     allowed_hosts=["testserver"])  # fmt: skip
        else:
            self.settings = Settings(home=home, allowed_hosts=["testserver"])
        self.db = Database.from_settings(self.settings)
        self.db.migrate()
        self.queue = JobQueue(self.settings)
        self.client = TestClient(create_app(self.settings, self.db, self.queue))
        self.client.headers["Authorization"] = f"Bearer {create_token(self.db, 'bench')}"
        self.client.get("/api/sweeps")  # warm: imports, connections
        self.queue.publish(0)  # the broker connection too (a message for no job is dropped)

    def close(self) -> None:
        self.client.close()
        if not self.settings.embedded_broker:
            with self.queue.app.connection_for_write() as conn:
                for kind in ("cpu", "gpu"):
                    conn.default_channel.queue_delete(self.settings.queue_name(kind))
        self.db.dispose()


def create_times(root: Path, pg: bool, sampler: str, repeat: int) -> list[float]:
    times = []
    for i in range(repeat):
        with pg_database() if pg else _nothing() as url:
            svc = Service(root / f"{sampler}-{i}", url)
            try:
                t0 = time.perf_counter()
                r = svc.client.post("/api/sweeps", json=sweep(sampler))
                times.append(time.perf_counter() - t0)
                assert r.status_code == 201, r.text
                assert len(r.json()["trial_list"]) == CONCURRENCY
            finally:
                svc.close()
    return times


def peer_times(root: Path, pg: bool, repeat: int) -> list[float]:
    times = []
    for i in range(repeat):
        with pg_database() if pg else _nothing() as url:
            svc = Service(root / f"jobs-{i}", url)
            try:
                t0 = time.perf_counter()
                for _ in range(CONCURRENCY):
                    job = {"kind": "synthetic", "config": {"steps": 100}}
                    assert svc.client.post("/api/jobs", json=job).status_code == 201
                times.append(time.perf_counter() - t0)
            finally:
                svc.close()
    return times


def late_step(root: Path, pg: bool, done: int) -> float:
    """A TPE sweep with `done` trials finished (rows and jobs as a driver leaves them), then
    one driver step: it finds no trial running and makes the next CONCURRENCY."""
    with pg_database() if pg else _nothing() as url:
        svc = Service(root / "late", url)
        try:
            sweep_id = svc.client.post("/api/sweeps", json=sweep("tpe")).json()["id"]
            rng = np.random.default_rng(0)
            with svc.db.session() as s:  # the first trials ran: their jobs succeeded
                s.execute(update(Job).values(state="succeeded", finished_at=utcnow()))
                s.execute(update(SweepTrial).values(state="complete", value=1.0))
                for n in range(CONCURRENCY, done):
                    lr = float(10 ** rng.uniform(-4, math.log10(0.5)))
                    params = {"lr": lr, "batch": int(rng.integers(8, 257)),
                              "work": int(rng.choice([10, 20, 50]))}  # fmt: skip
                    job = lifecycle.create_job(s, "synthetic", {}, max_attempts=1)
                    job.state = "succeeded"
                    s.add(SweepTrial(sweep_id=sweep_id, number=n, params=params, seed=n % 3,
                                     job_id=job.id, state="complete",
                                     value=(math.log10(lr) + 2) ** 2, intermediate={},
                                     pruner_attrs={}))  # fmt: skip
            driver = SweepDriver(svc.settings, svc.db, svc.queue)
            t0 = time.perf_counter()
            driver.tick()
            return time.perf_counter() - t0
        finally:
            svc.close()


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--done", type=int, default=900)
    parser.add_argument("--pg", action="store_true", help="PostgreSQL + Redis as well")
    args = parser.parse_args()
    modes = [("embedded", False)] + ([("postgresql+redis", True)] if args.pg else [])
    with tempfile.TemporaryDirectory() as tmp:
        for label, pg in modes:
            root = Path(tmp) / label
            rand = create_times(root, pg, "random", args.repeat)
            tpe = create_times(root, pg, "tpe", args.repeat)
            jobs = peer_times(root, pg, args.repeat)
            late = late_step(root, pg, args.done)
            p50 = statistics.median
            print(f"[{label}] 1,000-trial sweep created, first {CONCURRENCY} trials queued:")
            print(f"  random: p50 {p50(rand) * 1e3:.0f} ms, max {max(rand) * 1e3:.0f} ms")
            print(f"  tpe:    p50 {p50(tpe) * 1e3:.0f} ms, max {max(tpe) * 1e3:.0f} ms")
            print(f"  peer, {CONCURRENCY} x POST /api/jobs: p50 {p50(jobs) * 1e3:.0f} ms "
                  f"(sweep / peer = {p50(rand) / p50(jobs):.2f})")  # fmt: skip
            print(f"  driver step with {args.done} trials finished (TPE, {CONCURRENCY} new): "
                  f"{late * 1e3:.0f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
