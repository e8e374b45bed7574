"""Service speed on embedded (SQLite + filesystem transport) and Redis + PostgreSQL.

Prints, per mode, from one run on one machine:
1. submit -> running latency p50/p99: POST /api/jobs to the worker's claim (the job row's
   started_at - created_at), one job at a time on an idle worker (synthetic, 1 step);
2. metric ingest points/s: batched inserts of 1,000 points (the worker's path), the whole
   worker path from a metrics.jsonl file, and a per-row INSERT peer;
3. a 1 M-point series read at 1,000 points (GET /api/jobs/ID/metrics), against reading
   all its rows (what a client-side downsampler would have to fetch);
4. SSE delivery latency: a metric row committed -> its event parsed by a streaming client.
Targets: dispatch p50 < 100 ms on Redis; ingest >= 50,000 points/s on PostgreSQL
(MLflow's batched logging: 1,000 metrics in 0.13 s = 7,700/s); 1 M-point query < 200 ms;
SSE < 500 ms. Run: .venv/bin/python bench/service.py [--jobs 30] [--points 1000000]
"""

import argparse
import json
import statistics
import tempfile
import threading
import time
import uuid
import warnings
from pathlib import Path

warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")

from fastapi.testclient import TestClient  # noqa: E402
from sqlalchemy import select, text  # noqa: E402

from backend import lifecycle  # noqa: E402
from backend.app import create_app  # noqa: E402
from backend.auth import create_token  # noqa: E402
from backend.db import Database  # noqa: E402
from backend.metricstore import insert_metrics  # noqa: E402
from backend.models import TERMINAL_STATES, Job, Metric  # noqa: E402
from backend.queue import JobQueue  # noqa: E402
from backend.settings import Settings  # noqa: E402
from backend.testing import (  # noqa: E402
    REDIS_URL,
    pg_database,
    service_env,
    start_worker,
    wait_for,
)
from worker.ingest import RunIngest  # noqa: E402


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


class Mode:
    def __init__(self, label: str, home: Path, database_url: str | None, broker_url: str | None):
        self.label = label
        home.mkdir(parents=True, exist_ok=True)
        queue = f"mimiclab-bench-{uuid.uuid4().hex[:8]}"
        self.settings = Settings(
            home=home,
            database_url=database_url,
            broker_url=broker_url,
            queue=queue,
            allowed_hosts=["testserver"],
        )
        self.db = Database(self.settings.db_url)
        self.db.migrate()
        self.client = TestClient(create_app(self.settings, self.db, JobQueue(self.settings)))
        self.auth = {"Authorization": f"Bearer {create_token(self.db, 'bench')}"}
        self.env = service_env(home, database_url, broker_url, queue=queue, poll_interval_s=0.5)

    def dispatch(self, jobs: int) -> list[float]:
        worker = start_worker(self.env, self.settings.home / "worker.log")
        try:
            self._submit_and_finish()  # warm-up: the worker is up and has run one job
            return [self._submit_and_finish() for _ in range(jobs)]
        finally:
            worker.stop()

    def _submit_and_finish(self) -> float:
        body = {"kind": "synthetic", "config": {"steps": 1, "work": 1}}
        job_id = self.client.post("/api/jobs", json=body, headers=self.auth).json()["id"]

        def done():
            with self.db.session() as s:
                job = s.get(Job, job_id)
                return job.state in TERMINAL_STATES and job

        job = wait_for(done, 120, f"bench job {job_id}", every=0.01)
        return (job.started_at - job.created_at).total_seconds()

    def new_job(self) -> int:
        with self.db.session() as s:
            job = lifecycle.create_job(s, "synthetic", {}, max_attempts=1)
            job.state = "running"
            s.flush()
            return job.id

    def ingest(self, points: int) -> dict[str, float]:
        out = {}
        job_id = self.new_job()
        rows = [
            {"job_id": job_id, "name": "loss", "step": k, "wall_time": k * 0.01, "value": 1 / k}
            for k in range(1, points + 1)
        ]
        t0 = time.perf_counter()
        for i in range(0, points, 1000):
            insert_metrics(self.db, rows[i : i + 1000])
        out["batched"] = points / (time.perf_counter() - t0)

        run_dir = Path(tempfile.mkdtemp(dir=self.settings.home))
        with (run_dir / "metrics.jsonl").open("w") as f:
            for k in range(1, points // 4 + 1):  # 4 metrics a row, as a learner logs
                row = {"step": k, "wall_time": k * 0.01, "a": k, "b": -k, "c": 0.5, "d": 1.5}
                f.write(json.dumps(row) + "\n")
        job_id = self.new_job()
        t0 = time.perf_counter()
        RunIngest(self.db, job_id, run_dir).metrics()
        out["from_file"] = points / (time.perf_counter() - t0)

        job_id, n = self.new_job(), min(points, 5000)
        t0 = time.perf_counter()
        with self.db.session() as s:
            for r in rows[:n]:
                s.add(Metric(**{**r, "job_id": job_id}))
                s.flush()  # one INSERT per point
        out["per_row"] = n / (time.perf_counter() - t0)
        return out

    def query(self, points: int, repeats: int = 5) -> dict[str, float]:
        job_id = self.new_job()
        for i in range(0, points, 5000):
            chunk = range(i + 1, min(points, i + 5000) + 1)
            insert_metrics(
                self.db,
                [
                    {"job_id": job_id, "name": "r", "step": k, "wall_time": 0.0, "value": k % 97}
                    for k in chunk
                ],
            )
        if not self.db.is_sqlite:
            with self.db.engine.begin() as conn:
                conn.execute(text("ANALYZE metrics"))
        url = f"/api/jobs/{job_id}/metrics?names=r&max_points=1000"
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            series = self.client.get(url, headers=self.auth).json()["series"][0]
            times.append(time.perf_counter() - t0)
        assert series["count"] == points and len(series["value"]) <= 1000
        t0 = time.perf_counter()
        with self.db.session() as s:
            n = len(
                s.execute(select(Metric.step, Metric.value).where(Metric.job_id == job_id)).all()
            )
        raw = time.perf_counter() - t0
        assert n == points
        return {"downsampled": statistics.median(times), "all_rows": raw}

    def sse(self, samples: int) -> list[float]:
        job_id = self.new_job()
        received: dict[int, float] = {}
        ready = threading.Event()

        def listen():
            with self.client.stream(
                "GET", f"/api/jobs/{job_id}/metrics/stream", headers=self.auth
            ) as r:
                for line in r.iter_lines():
                    ready.set()
                    if line.startswith("data: ") and '"step"' in line:
                        received[json.loads(line[6:])["step"]] = time.perf_counter()
                        if len(received) == samples:
                            return

        t = threading.Thread(target=listen, daemon=True)
        t.start()
        ready.wait(10)
        sent = {}
        for k in range(1, samples + 1):
            time.sleep(0.137)  # off the stream's poll period, so delays sample its phase
            sent[k] = time.perf_counter()
            insert_metrics(
                self.db, [{"job_id": job_id, "name": "x", "step": k, "wall_time": 0, "value": 1}]
            )
        t.join(30)
        with self.db.session() as s:
            s.execute(text("UPDATE jobs SET state = 'succeeded' WHERE id = :i"), {"i": job_id})
        return [received[k] - sent[k] for k in sent if k in received]

    def close(self) -> None:
        self.client.close()
        self.db.dispose()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=30, help="dispatch samples per mode")
    ap.add_argument("--points", type=int, default=1_000_000, help="series length for the query")
    ap.add_argument("--ingest-points", type=int, default=200_000)
    ap.add_argument("--sse", type=int, default=20, help="SSE samples per mode")
    args = ap.parse_args()
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp, pg_database() as pg_url:
        modes = [
            ("embedded (SQLite + filesystem)", Path(tmp) / "embedded", None, None),
            ("Redis + PostgreSQL", Path(tmp) / "server", pg_url, f"{REDIS_URL}/13"),
        ]
        for label, home, db_url, broker in modes:
            mode = Mode(label, home, db_url, broker)
            print(f"== {label}", flush=True)
            d = mode.dispatch(args.jobs)
            print(
                f"submit -> running  p50 {pct(d, 50) * 1e3:7.1f} ms"
                f"   p99 {pct(d, 99) * 1e3:7.1f} ms"
                f"   ({len(d)} jobs)",
                flush=True,
            )
            ing = mode.ingest(args.ingest_points)
            print(
                f"ingest  batched {ing['batched']:9,.0f} pts/s   from metrics.jsonl "
                f"{ing['from_file']:9,.0f} pts/s   per-row peer {ing['per_row']:7,.0f} pts/s"
                f"   (batched/per-row {ing['batched'] / ing['per_row']:.1f}x)",
                flush=True,
            )
            q = mode.query(args.points)
            print(
                f"{args.points:,}-point series at 1,000 points  {q['downsampled'] * 1e3:7.1f} ms"
                f"   all rows {q['all_rows'] * 1e3:7.1f} ms"
                f"   (ratio {q['all_rows'] / q['downsampled']:.1f}x)",
                flush=True,
            )
            lat = mode.sse(args.sse)
            print(
                f"SSE delivery  p50 {pct(lat, 50) * 1e3:6.1f} ms   max {max(lat) * 1e3:6.1f} ms"
                f"   (poll {mode.settings.sse_poll_s * 1e3:.0f} ms)",
                flush=True,
            )
            results[label] = {"dispatch_p50": pct(d, 50), "ingest": ing["batched"], "query": q}
            mode.close()
    emb, srv = results.values()
    print("== ratios (embedded / Redis + PostgreSQL)")
    print(
        f"dispatch p50 {emb['dispatch_p50'] / srv['dispatch_p50']:.2f}x   "
        f"ingest {emb['ingest'] / srv['ingest']:.2f}x   "
        f"query {emb['query']['downsampled'] / srv['query']['downsampled']:.2f}x"
    )


if __name__ == "__main__":
    main()
