"""The sweep page in a real Chromium against `mimiclab serve` (embedded), on a sweep of real
synthetic runs: the sweeps list, the trial table (parameters, seed, state, objective, the
step a pruned trial stopped at), the importances, the parallel coordinates, the group curves
with their bands, and "Clone best as job". Screenshot: out/dashboard/sweep.png."""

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
SWEEP = {
    "name": "page",
    "base": {"kind": "synthetic", "config": {**SYNTHETIC, "steps": 1000, "checkpoint_every": 100}},
    # two step sizes that converge and one so small that it lags them from the first step
    "space": {"lr": [0.05, 0.02, 0.00001]},
    "seeds": 2,
    "objective": {"metric": "loss", "mode": "last", "direction": "min"},
    "budget": {"concurrency": 2},
    "sampler": {"type": "grid"},
    # one worker runs the trials in turn: the four of the first two points start with fewer
    # than four finished, so only the laggard's two are judged, and pruned
    "pruner": {"type": "median", "startup_trials": 4},
}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    home = tmp_path_factory.mktemp("sweep-page")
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


def test_the_sweep_page_shows_trials_importances_groups_and_clones_the_best(served):
    assert CHROMIUM, "Chromium is needed: apt-get install -y chromium"
    url, token, http, proc = served
    r = http.post("/api/sweeps", json=SWEEP)
    assert r.status_code == 201, r.text
    sweep_id = r.json()["id"]
    try:
        final = wait_for(lambda: (s := http.get(f"/api/sweeps/{sweep_id}").json())["state"]
                         == "finished" and s, 300, "the sweep to finish", every=0.5)  # fmt: skip
    except TimeoutError:
        raise AssertionError(proc.tail(60)) from None
    trials = final["trial_list"]
    pruned = [t for t in trials if t["state"] == "pruned"]
    assert [t["params"]["lr"] for t in pruned] == [0.00001, 0.00001], trials
    best = final["best"]
    for t in pruned:  # cancelled at a checkpoint of the step it had reached: resumable
        job = http.get(f"/api/jobs/{t['job_id']}").json()
        assert job["state"] == "cancelled" and job["checkpoint_step"] >= t["pruned_step"]
        assert http.get(f"/api/jobs/{t['job_id']}/checkpoints").json()

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
        page.goto(f"{url}/#token={token}&next=/sweeps")
        row = page.locator("tr.sweep-row")
        expect(row).to_have_count(1)
        expect(row).to_contain_text("page")
        expect(row).to_contain_text("6 / 6")
        row.click()
        expect(page.locator("#sweep-state")).to_have_text("finished")
        rows = page.locator("tr.trial-row")
        expect(rows).to_have_count(6)
        for t in pruned:  # the step each pruned trial stopped at
            cell = page.locator(f"tr.trial-row[data-trial='{t['number']}'] .pruned-at")
            expect(cell).to_have_text(str(t["pruned_step"]))
        first = page.locator("tr.trial-row[data-trial='0']")
        expect(first).to_contain_text("complete")
        expect(first.locator(".objective")).to_have_text(re.compile(r"^\d"))
        expect(page.locator("#best")).to_contain_text(f"trial #{best['number']}")
        expect(page.locator("tr.importance[data-param='lr']")).to_contain_text("100.0 %")
        expect(page.locator("svg.parallel polyline.trial-line")).to_have_count(6)
        expect(page.locator("svg.parallel polyline.t-pruned")).to_have_count(2)
        chart = page.locator("figure.chart[data-metric='loss by group']")
        expect(chart).to_be_visible()
        labels = chart.locator(".u-legend .u-label")
        for group in ("lr=0.05", "lr=0.02", "lr=1e-05"):  # a line (and its band) per point
            exact = re.compile(rf"^{re.escape(group)} \(2 seeds\)$")
            expect(labels.filter(has_text=exact)).to_have_count(1)
        assert int(chart.get_attribute("data-points")) == 3 * 200
        page.select_option("#group-stat", "iqm")
        expect(chart).to_be_visible()
        SHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=SHOTS / "sweep.png", full_page=True)
        page.click("#clone-best")
        page.wait_for_url(re.compile(r"#/jobs/\d+$"))
        clone_id = int(page.url.rsplit("/", 1)[1])
        browser.close()
    clone = http.get(f"/api/jobs/{clone_id}").json()
    assert clone["source_job_id"] == best["job_id"]
    assert clone["config"]["lr"] == best["params"]["lr"] and clone["config"]["seed"] == best["seed"]
