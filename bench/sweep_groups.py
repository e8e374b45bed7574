"""A group of 20 seeds × 100 k points each drawn in the browser (goal: under 1 s).

A sweep of one point and 20 seeds, each trial's job holding N (default 100,000) `loss`
points (written as a worker's ingest writes them); Debian's Chromium (via Playwright) opens
the sweep's page against the API on embedded defaults (SQLite, uvicorn in this process, as
bench/dashboard.py). Prints the median of --repeat openings: navigation -> the group curve
drawn with its band (the frame after its data is set), and the /groups request inside it
(20 series read downsampled, interpolated, IQM + 2,000 bootstrap resamples); the same for
20 × 1,000 points (peer: how the cost grows with the runs).
Run: .venv/bin/python bench/sweep_groups.py [--points 100000] [--seeds 20] [--repeat 3]
"""

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import httpx
from dashboard import Api  # bench/dashboard.py: the API served in this process
from playwright.sync_api import sync_playwright

from backend.metricstore import insert_metrics

DRAWN = """() => {
  const c = document.querySelector("figure.chart[data-metric='loss by group']");
  return c && Number(c.dataset.points) > 0 && c.querySelector("canvas");
}"""
GROUPS_REQUEST = """() => {
  const r = performance.getEntriesByType("resource").find((e) => /\\/groups\\?/.test(e.name));
  return r ? r.responseEnd - r.startTime : 0;
}"""


def make_sweep(api: Api, seeds: int, points: int) -> int:
    http = httpx.Client(base_url=api.url, headers={"Authorization": f"Bearer {api.token}"})
    doc = {
        "name": f"{seeds} seeds x {points}",
        "base": {"kind": "synthetic", "config": {"steps": points}},
        "space": {"lr": [0.01]},
        "seeds": seeds,
        "objective": {"metric": "loss"},
        "budget": {"concurrency": seeds},
        "sampler": {"type": "grid"},
    }
    sweep = http.post("/api/sweeps", json=doc).json()
    for t in sweep["trial_list"]:
        for start in range(1, points + 1, 50_000):
            insert_metrics(api.db, [
                {"job_id": t["job_id"], "name": "loss", "step": k, "wall_time": k * 0.01,
                 "value": 1.0 / k + 0.01 * t["seed"] + 0.001 * (k % 7)}
                for k in range(start, min(points, start + 49_999) + 1)
            ])  # fmt: skip
    return sweep["id"]


def open_page(page, api: Api, sweep_id: int) -> tuple[float, float]:
    page.goto("about:blank")
    page.goto(f"{api.url}/#/sweeps/{sweep_id}")
    page.wait_for_function(DRAWN, timeout=60_000, polling="raf")
    drawn = page.evaluate("new Promise((r) => requestAnimationFrame(() => r(performance.now())))")
    return drawn, page.evaluate(GROUPS_REQUEST)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    with tempfile.TemporaryDirectory() as tmp:
        api = Api(Path(tmp) / "home")
        try:
            t0 = time.perf_counter()
            big = make_sweep(api, args.seeds, args.points)
            small = make_sweep(api, args.seeds, 1000)
            print(
                f"wrote {args.seeds} x {args.points:,} points in {time.perf_counter() - t0:.0f} s"
            )
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
                page = browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
                page.goto(f"{api.url}/#token={api.token}&next=/sweeps")
                page.wait_for_selector("tr.sweep-row")
                for label, sweep_id, n in (("peer", small, 1000), ("group", big, args.points)):
                    runs = [open_page(page, api, sweep_id) for _ in range(args.repeat + 1)][1:]
                    drawn = statistics.median(r[0] for r in runs)
                    request = statistics.median(r[1] for r in runs)
                    print(f"{label}: {args.seeds} seeds x {n:,} points drawn in {drawn:.0f} ms "
                          f"(the /groups request: {request:.0f} ms)")  # fmt: skip
                browser.close()
        finally:
            api.close()


if __name__ == "__main__":
    main()
