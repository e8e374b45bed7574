"""The Compare page's "as one group" in a real Chromium against `mimiclab serve` (embedded), on
three real synthetic runs (three seeds of one config): the runs drawn as one curve, mean or IQM
with the service's bootstrap 95 % band, and the service's refusal shown as its words when the
x axis asks for a `samples` metric the runs do not log.
Screenshot: out/dashboard/compare_group.png."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import expect, sync_playwright

from backend.testing import SYNTHETIC, Proc, free_port, service_env, wait_for

REPO = Path(__file__).resolve().parents[2]
SHOTS = REPO / "out" / "dashboard"
MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    home = tmp_path_factory.mktemp("compare-group")
    port = free_port()
    env = service_env(home, None, None, port=port)
    proc = Proc([*MIMICLAB, "serve"], env, home / "serve.log")
    url = f"http://127.0.0.1:{port}"

    def up() -> bool:
        try:
            return httpx.get(f"{url}/api/ready", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    wait_for(up, 60, "mimiclab serve to answer", every=0.2)
    out = subprocess.run([*MIMICLAB, "token", "create", "--name", "browser"], env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    token = out.stdout.strip().splitlines()[-1]
    http = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=30)
    yield url, token, http, proc
    http.close()
    proc.stop(60)


def test_compare_draws_three_runs_as_one_group_and_shows_the_services_refusal(served):
    assert CHROMIUM, "Chromium is needed: apt-get install -y chromium"
    url, token, http, proc = served
    ids = []
    for seed in range(3):
        config = {**SYNTHETIC, "steps": 60, "checkpoint_every": 30, "seed": seed}
        r = http.post("/api/jobs", json={"kind": "synthetic", "config": config, "name": f"s{seed}"})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    for job_id in ids:
        try:
            wait_for(lambda j=job_id: http.get(f"/api/jobs/{j}").json()["state"] == "succeeded",
                     180, f"job {job_id} to succeed", every=0.3)  # fmt: skip
        except TimeoutError:
            raise AssertionError(proc.tail(60)) from None
    # what the page should draw: the service's own group curve of the three seeds
    group = {"job_ids": ",".join(map(str, ids)), "metric": "loss", "points": 200}
    want = http.get("/api/groups/curve", params=group).json()
    assert want["runs"] == 3 and len(want["x"]) == 200
    assert any(lo < hi for lo, hi in zip(want["low"], want["high"], strict=True))  # seeds differ

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
        requests: list[str] = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(f"{url}/#token={token}&next=/compare?ids={','.join(map(str, ids))}")
        expect(page.locator(".run-chip")).to_have_count(3)
        page.select_option("select[aria-label=metric]", "loss")
        single = page.locator("figure.chart[data-metric='loss'] .u-legend .u-label")
        for job_id, seed in zip(ids, range(3), strict=True):  # the default: one line per run
            expect(single.filter(has_text=f"#{job_id} s{seed}")).to_have_count(1)
        assert not any("/api/groups/curve" in u for u in requests)

        page.check("#as-group")
        chart = page.locator("figure.chart[data-metric='loss as one group']")
        expect(chart).to_be_visible()
        labels = chart.locator(".u-legend .u-label")
        # one centre line with its band (uPlot's two hidden edge series), no single runs
        expect(labels.filter(has_text=re.compile(r"^3 jobs \(mean\)$"))).to_have_count(1)
        expect(labels.filter(has_text=re.compile(r"^3 jobs \(mean\) (min|max)$"))).to_have_count(2)
        expect(labels.filter(has_text=re.compile(r"^#\d+"))).to_have_count(0)
        expect(chart).to_have_attribute("data-points", "200")
        expect(chart.locator("canvas")).to_have_count(1)
        expect(page.locator(".group-chart")).to_contain_text("across the 3 runs")
        page.select_option("#compare-stat", "iqm")
        expect(labels.filter(has_text=re.compile(r"^3 jobs \(IQM\)$"))).to_have_count(1)
        assert any("stat=iqm" in u and "/api/groups/curve" in u for u in requests)
        SHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=SHOTS / "compare_group.png", full_page=True)

        # synthetic runs log no `samples` metric: the service's 422, in its words, no chart
        page.select_option("select[aria-label='x axis']", "samples")
        error = page.locator("#group-error")
        expect(error).to_have_text(f"job {ids[0]} logs no 'samples' metric to draw against")
        expect(chart).to_have_count(0)
        page.select_option("select[aria-label='x axis']", "wall_time")  # and back to a curve
        expect(error).to_have_count(0)
        expect(labels.filter(has_text=re.compile(r"^3 jobs \(IQM\)$"))).to_have_count(1)
        page.uncheck("#as-group")  # the overlay of single runs again
        expect(single.filter(has_text=re.compile(r"^#\d+ s\d$"))).to_have_count(3)
        browser.close()
