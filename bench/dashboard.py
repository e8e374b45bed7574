"""Dashboard speed measured in a real Chromium (Debian's, via Playwright) against the API on
embedded defaults (SQLite), served by uvicorn in this process (no worker: the bench writes the
rows a worker's ingest would).

Prints, from one run on one machine:
1. curves open: navigation to a job page -> every chart drawn with its points, for a job with
   N (default 1 M) points in each of its series, against the same page for a job of 1,000
   points per series (peer: the ratio shows whether the cost grows with the run);
2. live point: a metric row inserted into the database (what the worker's ingest does) -> the
   chart showing it (a MutationObserver in the page stamps the moment), p50 / max;
3. jobs table with J (default 10,000) jobs: first paint of the table, a search typed into the
   box -> the filtered rows shown, a state filter click -> rows shown, next page -> rows shown;
   and GET /api/dashboard/jobs against GET /api/jobs (full configs) for one page of 100.
The last line is one JSON object with every figure.
Run: .venv/bin/python bench/dashboard.py [--points 1000000] [--jobs 10000] [--live 20]
"""

import argparse
import json
import os
import shutil
import statistics
import tempfile
import threading
import time
from pathlib import Path

import httpx
import uvicorn
from playwright.sync_api import sync_playwright
from sqlalchemy import text

from backend import lifecycle
from backend.app import create_app
from backend.auth import create_token
from backend.db import Database
from backend.metricstore import insert_metrics
from backend.models import Job
from backend.settings import Settings
from backend.testing import free_port, wait_for

SERIES = ("episode_length", "episode_return", "loss")
TRAIN_CONFIG = {
    "env": {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk"}},
    "algo": {"name": "ppo", "gamma": 0.95, "lam": 0.95, "clip_ratio": 0.2, "actor_lr": 2e-5},
    "policy": {"hidden": [1024, 512], "value_hidden": [1024, 512], "activation": "relu"},
    "rollout": {"samples_per_iter": 4096, "num_envs": 8},
    "iterations": 1000,
    "seed": 0,
}


def new_job(db: Database, name: str, state: str = "running") -> int:
    with db.session() as s:
        job = lifecycle.create_job(s, "train", TRAIN_CONFIG, max_attempts=3, name=name)
        job.state = state
        job_id = job.id
    return job_id


def fill(db: Database, job_id: int, points: int) -> None:
    for start in range(1, points + 1, 20_000):
        rows = [
            {"job_id": job_id, "name": n, "step": k, "wall_time": k * 0.01, "value": v}
            for k in range(start, min(points, start + 19_999) + 1)
            for n, v in zip(SERIES, (200 + (k % 50), (k % 97) * 0.3, 1.0 / k), strict=True)
        ]
        insert_metrics(db, rows)


class Api:
    def __init__(self, home: Path):
        self.settings = Settings(home=home)
        self.db = Database(self.settings.db_url)
        self.db.migrate()
        self.port = free_port()
        config = uvicorn.Config(
            create_app(self.settings, self.db), host="127.0.0.1", port=self.port, log_level="error"
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        self.url = f"http://127.0.0.1:{self.port}"
        wait_for(lambda: self.server.started, 30, "uvicorn to start")
        self.token = create_token(self.db, "bench")

    def close(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)
        self.db.dispose()


CHARTS_DRAWN = """(n) => {
  const charts = [...document.querySelectorAll('figure.chart')];
  return charts.length >= n && charts.every((c) => Number(c.dataset.points) > 0
    && c.querySelector('canvas'));
}"""


SERIES_REQUEST = """() => {
  const r = performance.getEntriesByType("resource").find((e) => /\\/metrics\\?/.test(e.name));
  return r ? [r.startTime, r.responseEnd] : [0, 0];
}"""


def open_curves(page, api: Api, job_id: int, charts: int) -> tuple[float, float, float]:
    """ms from navigation start to every chart drawn (the frame after its data is set), and
    when the series request went out and its response ended."""
    page.goto("about:blank")  # a fresh document: nothing cached in the page
    page.goto(f"{api.url}/#/jobs/{job_id}")
    page.wait_for_function(CHARTS_DRAWN, arg=charts, timeout=60_000, polling="raf")
    drawn = page.evaluate("new Promise((r) => requestAnimationFrame(() => r(performance.now())))")
    start, end = page.evaluate(SERIES_REQUEST)
    return drawn, start, end


def bench_curves(page, api: Api, points: int, repeats: int) -> dict:
    big = new_job(api.db, "big", state="succeeded")
    small = new_job(api.db, "small", state="succeeded")
    t0 = time.perf_counter()
    fill(api.db, big, points)
    fill(api.db, small, 1000)
    print(f"  wrote {points:,} points x {len(SERIES)} series in {time.perf_counter() - t0:.1f} s")
    out = {}
    for label, job_id in (("1k", small), ("big", big)):
        runs = [open_curves(page, api, job_id, len(SERIES)) for _ in range(repeats + 1)][1:]
        out[label] = statistics.median(r[0] for r in runs)
        out[f"{label}_request"] = statistics.median(r[2] - r[1] for r in runs)
        out[f"{label}_sent"] = statistics.median(r[1] for r in runs)
        print(
            f"  curves of the {label} job open in {out[label]:.0f} ms (median of {repeats});"
            f" series request sent at {out[f'{label}_sent']:.0f} ms, answered in"
            f" {out[f'{label}_request']:.0f} ms"
        )
    return out


LIVE_WATCH = """() => {
  window.__seen = [];
  const chart = document.querySelector("figure.chart[data-metric=loss]");
  new MutationObserver(() => window.__seen.push([Number(chart.dataset.points), Date.now()]))
    .observe(chart, { attributes: true, attributeFilter: ["data-points"] });
}"""


def bench_live(page, api: Api, samples: int) -> list[float]:
    job_id = new_job(api.db, "live", state="running")
    fill(api.db, job_id, 100)
    page.goto("about:blank")
    page.goto(f"{api.url}/#/jobs/{job_id}")
    page.wait_for_function(CHARTS_DRAWN, arg=len(SERIES), timeout=60_000)
    page.evaluate(LIVE_WATCH)
    time.sleep(1.0)  # the stream is open and idle
    latencies = []
    for i in range(samples):
        step = 101 + i
        sent = time.time() * 1000
        insert_metrics(
            api.db,
            [
                {
                    "job_id": job_id,
                    "name": "loss",
                    "step": step,
                    "wall_time": step * 0.01,
                    "value": 0.01,
                }
            ],
        )
        want = 100 + i + 1
        page.wait_for_function(
            f"() => window.__seen.some(([n]) => n >= {want})", timeout=10_000, polling=20
        )
        shown = page.evaluate(f"window.__seen.find(([n]) => n >= {want})[1]")
        latencies.append(shown - sent)
        time.sleep(0.3)
    with api.db.session() as s:
        s.execute(text("UPDATE jobs SET state = 'succeeded' WHERE id = :i"), {"i": job_id})
    return latencies


def insert_jobs(db: Database, count: int) -> None:
    states = ["succeeded", "failed", "cancelled", "running", "queued"]
    motions = ["walk", "run", "spinkick", "backflip", "jump"]
    with db.session() as s:
        for i in range(count):
            config = {
                **TRAIN_CONFIG,
                "env": {**TRAIN_CONFIG["env"], "kwargs": {"motion": motions[i % 5]}},
            }
            s.add(
                Job(
                    kind="train",
                    config=config,
                    name=f"sweep-{i:05d}",
                    state=states[i % 5],
                    max_attempts=3,
                    attempts=1,
                    progress_done=i % 100,
                    progress_total=100,
                    progress_unit="iterations",
                )
            )


ROWS_SHOWN = """([first, count]) => {
  const rows = document.querySelectorAll('tr.job-row');
  return rows.length === count && (!first || rows[0].dataset.job === String(first));
}"""


def bench_table(page, api: Api, jobs: int) -> dict:
    t0 = time.perf_counter()
    insert_jobs(api.db, jobs)
    print(f"  wrote {jobs:,} jobs in {time.perf_counter() - t0:.1f} s")
    with api.db.session() as s:
        ids = [r[0] for r in s.execute(text("SELECT id FROM jobs ORDER BY id DESC")).all()]
        needle = s.execute(
            text("SELECT id, name FROM jobs WHERE name = :n"), {"n": f"sweep-{jobs // 2:05d}"}
        ).first()
        newest_failed = s.execute(
            text("SELECT id FROM jobs WHERE state = 'failed' ORDER BY id DESC LIMIT 1")
        ).scalar()
    out = {}
    page.goto("about:blank")
    page.goto(f"{api.url}/#/jobs")
    page.wait_for_function(ROWS_SHOWN, arg=[ids[0], 100], timeout=60_000)
    out["first_paint"] = page.evaluate("performance.now()")

    def timed(action, arg) -> float:
        start = page.evaluate("performance.now()")
        action()
        page.wait_for_function(ROWS_SHOWN, arg=arg, timeout=30_000, polling="raf")
        return page.evaluate("performance.now()") - start

    # search: the box waits 250 ms after the last key before it asks (debounce), included
    out["search"] = timed(lambda: page.fill("input.search", needle[1]), [needle[0], 1])
    out["clear"] = timed(lambda: page.fill("input.search", ""), [ids[0], 100])
    out["state_filter"] = timed(lambda: page.click("button.chip.c-failed"), [newest_failed, 100])
    out["next_page"] = timed(lambda: page.click("text=Older ›"), [None, 100])
    for k, v in out.items():
        print(f"  jobs table: {k.replace('_', ' ')} {v:.0f} ms")
    auth = {"Authorization": f"Bearer {api.token}"}
    with httpx.Client(base_url=api.url, headers=auth, timeout=30) as http:
        for label, path in (
            ("slim", "/api/dashboard/jobs?limit=100"),
            ("full", "/api/jobs?limit=100"),
        ):
            times = []
            for _ in range(10):
                t = time.perf_counter()
                r = http.get(path)
                times.append((time.perf_counter() - t) * 1000)
                assert r.status_code == 200, r.text
            out[f"api_{label}_ms"] = statistics.median(times)
            out[f"api_{label}_kb"] = len(r.content) / 1024
    print(
        f"  one page of 100: /api/dashboard/jobs {out['api_slim_ms']:.0f} ms,"
        f" {out['api_slim_kb']:.0f} KiB; /api/jobs {out['api_full_ms']:.0f} ms,"
        f" {out['api_full_kb']:.0f} KiB"
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=1_000_000, help="points per series")
    ap.add_argument("--jobs", type=int, default=10_000)
    ap.add_argument("--live", type=int, default=20, help="live-point samples")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("needs Chromium: apt-get install -y chromium")
    if not (Path(__file__).resolve().parents[1] / "frontend" / "dist" / "index.html").exists():
        raise SystemExit("needs the built dashboard: make frontend")
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores shared)")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        api = Api(Path(tmp))
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(f"{api.url}/#token={api.token}&next=/jobs")
        page.wait_for_selector("h2")
        try:
            print("== curves")
            curves = bench_curves(page, api, args.points, args.repeats)
            print("== live point")
            live = bench_live(page, api, args.live)
            print(f"  p50 {statistics.median(live):.0f} ms, max {max(live):.0f} ms ({len(live)})")
            print("== jobs table")
            table = bench_table(page, api, args.jobs)
        finally:
            browser.close()
            api.close()
    result = {
        "points_per_series": args.points,
        "curves_open_ms": round(curves["big"]),
        "curves_open_1k_ms": round(curves["1k"]),
        "curves_ratio_to_1k": round(curves["big"] / curves["1k"], 2),
        "series_request_ms": round(curves["big_request"]),
        "series_request_1k_ms": round(curves["1k_request"]),
        "live_point_p50_ms": round(statistics.median(live)),
        "live_point_max_ms": round(max(live)),
        "jobs": args.jobs,
        **{
            f"table_{k}_ms" if not k.startswith("api") else k: round(v, 1) for k, v in table.items()
        },
        "load_average": round(os.getloadavg()[0], 2),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
