"""The dashboard in a real Chromium (Debian's, driven by Playwright) against `mimiclab serve` on
embedded defaults, used as a researcher would: sign in, submit from the form, watch curves grow,
play a clip, compare, cancel, upload a motion, view it in 3D. A screenshot of every page lands
in out/dashboard/ (the test artefacts)."""

import io
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
import yaml
from PIL import Image, ImageChops
from playwright.sync_api import Page, expect, sync_playwright

from backend.testing import SYNTHETIC, Proc, free_port, service_env, wait_for

REPO = Path(__file__).resolve().parents[2]
SHOTS = REPO / "out" / "dashboard"
MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# a synthetic run slow enough to watch (about 20 steps a second here), fast enough to finish
WATCHED = {**SYNTHETIC, "steps": 400, "work": 40, "checkpoint_every": 100}


def test_chromium_and_the_built_dashboard_are_there():
    """Not a skip: the browser tests need both, and say so here if either is missing."""
    assert CHROMIUM, "Chromium is needed: apt-get install -y chromium"
    assert (REPO / "frontend" / "dist" / "index.html").exists(), "build it: make frontend"


class Served:
    def __init__(self, home: Path):
        self.home, self.port = home, free_port()
        env = service_env(home, None, None, port=self.port)
        self.proc = Proc([*MIMICLAB, "serve"], env, home / "serve.log")
        self.url = f"http://127.0.0.1:{self.port}"
        wait_for(self._up, 60, "mimiclab serve to answer", every=0.2)
        out = subprocess.run(
            [*MIMICLAB, "token", "create", "--name", "browser"],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        self.token = out.stdout.strip().splitlines()[-1]
        self.http = httpx.Client(
            base_url=self.url, headers={"Authorization": f"Bearer {self.token}"}, timeout=30
        )

    def _up(self) -> bool:
        try:
            return httpx.get(f"{self.url}/api/ready", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    def submit(self, kind: str, config: dict, **extra) -> int:
        r = self.http.post("/api/jobs", json={"kind": kind, "config": config, **extra})
        assert r.status_code == 201, r.text
        return r.json()["id"]

    def job(self, job_id: int) -> dict:
        return self.http.get(f"/api/jobs/{job_id}").json()

    def wait(self, job_id: int, states: set[str], timeout: float = 120) -> dict:
        try:
            return wait_for(
                lambda: (j := self.job(job_id))["state"] in states and j, timeout, f"job {job_id}"
            )
        except TimeoutError:
            raise AssertionError(self.proc.tail(60)) from None


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    server = Served(tmp_path_factory.mktemp("dashboard"))
    yield server
    server.http.close()
    server.proc.stop(60)


@pytest.fixture(scope="module")
def browser():
    assert CHROMIUM, "Chromium is needed: apt-get install -y chromium"
    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM,
            args=["--no-sandbox", "--disable-background-networking", "--disable-component-update"],
        )
        yield b
        b.close()


@pytest.fixture
def page(browser, served):
    """A fresh browser context, signed in by the link `mimiclab serve` prints."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    pg = context.new_page()
    pg.urls = []
    pg.on("request", lambda r: pg.urls.append(r.url))
    pg.goto(f"{served.url}/#token={served.token}&next=/jobs")
    expect(pg.locator("h2", has_text="Jobs")).to_be_visible()
    yield pg
    assert not any(served.token in u for u in pg.urls), "the token went into a URL"
    context.close()


def shot(page: Page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=SHOTS / f"{name}.png", full_page=True)


def test_sign_in_with_a_pasted_token_and_sign_out(browser, served):
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    page = context.new_page()
    urls: list[str] = []
    page.on("request", lambda r: urls.append(r.url))
    page.goto(served.url)
    page.fill("#token", "mlt_not-a-token")
    page.click("button[type=submit]")
    expect(page.get_by_role("alert")).to_contain_text("refused")
    shot(page, "signin")
    page.fill("#token", served.token)
    page.click("button[type=submit]")
    expect(page.locator("h2", has_text="Jobs")).to_be_visible()
    assert page.evaluate("localStorage.getItem('mimiclab.token')") == served.token
    page.click("#signout")
    expect(page.locator("#token")).to_be_visible()
    assert page.evaluate("localStorage.getItem('mimiclab.token')") is None
    assert not any(served.token in u for u in urls)
    context.close()


def test_submit_a_render_job_from_the_form_and_play_its_clip(page, served):
    page.goto(f"{served.url}/#/submit")
    page.select_option("#kind", "render")
    expect(page.locator("[data-field=width] input")).to_have_value("480")  # the schema default
    page.fill("[data-field=motion] input", "walk")
    page.fill("[data-field=seconds] input", "1")
    page.fill("[data-field=width] input", "96")
    page.fill("[data-field=height] input", "96")
    page.click("text=+ new")
    page.fill("input[aria-label='new experiment name']", "form-renders")
    page.click("button:has-text('Create')")
    expect(page.locator("#experiment option:checked")).to_have_text("form-renders")
    shot(page, "submit")
    page.click("button[type=submit]")
    page.wait_for_url(re.compile(r"#/jobs/\d+$"))
    job_id = int(page.url.rsplit("/", 1)[1])
    job = served.job(job_id)
    assert job["config"]["width"] == 96
    experiments = {x["name"]: x["id"] for x in served.http.get("/api/experiments").json()}
    assert job["experiment_id"] == experiments["form-renders"]
    expect(page.locator(".headline .badge")).to_have_text("succeeded", timeout=120_000)
    page.click(".tabs a:has-text('clips')")
    video = page.locator("video.clip-video")
    expect(video).to_be_visible()
    video.evaluate("v => v.play()")
    wait_for(lambda: video.evaluate("v => v.currentTime") > 0.1, 20, "the clip to play")
    shot(page, "clips")


def submit_form(page: Page, served, fields: dict[str, str], kind: str | None = None) -> dict:
    """Fill the Submit form's fields (by config path; on a fresh form of `kind` if given),
    submit, and wait for the job to end; the job."""
    if kind:
        page.goto(f"{served.url}/#/submit")
        page.select_option("#kind", kind)
    for path, value in fields.items():
        page.fill(f"[data-field='{path}'] input", value)
    page.click("button[type=submit]")
    page.wait_for_url(re.compile(r"#/jobs/\d+$"))
    return served.wait(int(page.url.rsplit("/", 1)[1]), {"succeeded", "failed"}, timeout=300)


def test_the_form_offers_the_shipped_policies_and_evaluates_one(page, served):
    page.goto(f"{served.url}/#/submit")
    page.select_option("#kind", "evaluate")
    options = page.locator("#pick-policies option")
    expect(options.first).to_have_attribute("value", re.compile(r"^policy:"))
    offered = set(options.evaluate_all("os => os.map(o => o.value)"))
    assert {"policy:walk", "policy:spinkick", "policy:amp_walk"} <= offered
    job = submit_form(page, served, {"source": "policy:walk", "episodes": "1"})
    assert job["state"] == "succeeded", job["error"]
    assert job["config"]["source"].endswith("policies/walk.pt")  # resolved at submit


def test_a_train_job_from_the_form_with_and_without_a_warm_start(page, served):
    """The form's optional warm-start section stays out of the config until it is filled in;
    filled in, its policy:NAME is resolved at submit and checked by the run."""
    plain = submit_form(
        page,
        served,
        {"iterations": "1", "rollout.samples_per_iter": "64", "eval_episodes": "0"},
        kind="train",
    )
    assert plain["state"] == "succeeded", plain["error"]
    assert plain["config"]["warm_start"] is None
    warm = submit_form(
        page, served, {"iterations": "1", "warm_start.policy": "policy:walk"}, "train"
    )
    assert warm["config"]["warm_start"]["policy"].endswith("policies/walk.pt")
    # the walk policy does not fit the form's default env (InvertedPendulum): the run says so
    assert warm["state"] == "failed" and "warm_start.policy" in warm["error"], warm["error"]


def test_a_bad_value_gets_the_apis_error_beside_its_field(page, served):
    before = served.http.get("/api/jobs").json()["total"]
    page.goto(f"{served.url}/#/submit")
    page.select_option("#kind", "render")
    page.fill("[data-field=motion] input", "walk")
    page.fill("[data-field=width] input", "14")
    page.click("button[type=submit]")
    error = page.locator("[data-field=width] .field-error")
    expect(error).to_contain_text("greater than or equal to 16")
    expect(page.locator("[data-field=height] .field-error")).to_have_count(0)
    shot(page, "submit-error")
    assert served.http.get("/api/jobs").json()["total"] == before  # nothing queued


def test_clone_with_changes_and_a_pasted_yaml_job(page, served):
    source = served.submit("synthetic", {**SYNTHETIC, "steps": 30}, name="original")
    served.wait(source, {"succeeded"})
    page.goto(f"{served.url}/#/jobs/{source}")
    page.click("text=Clone with changes")
    steps = page.locator("[data-field=steps] input")
    expect(steps).to_have_value("30")  # prefilled from the job
    expect(page.locator("#kind")).to_be_disabled()
    steps.fill("12")
    page.click("button[type=submit]")
    page.wait_for_url(re.compile(rf"#/jobs/(?!{source}$)\d+$"))
    clone = served.job(int(page.url.rsplit("/", 1)[1]))
    assert clone["source_job_id"] == source and clone["config"]["steps"] == 12
    assert clone["config"]["work"] == SYNTHETIC["work"]  # the rest kept

    page.goto(f"{served.url}/#/submit")
    page.click(".tabs button:has-text('YAML')")
    yaml_box = page.locator("textarea[name=yaml]")
    yaml_box.fill("kind: synthetic\nname: pasted\nconfig: {steps: -3}\n")
    page.click("button[type=submit]")
    expect(page.get_by_role("alert")).to_contain_text("steps: Input should be greater than")
    yaml_box.fill("kind: synthetic\nname: pasted\nconfig: {steps: 3, work: 1}\n")
    page.click("button[type=submit]")
    page.wait_for_url(re.compile(r"#/jobs/\d+$"))
    pasted = served.job(int(page.url.rsplit("/", 1)[1]))
    assert pasted["name"] == "pasted" and pasted["config"]["steps"] == 3


def test_a_training_curve_gains_points_without_a_reload(page, served):
    job_id = served.submit("synthetic", WATCHED, name="watched")
    page.goto(f"{served.url}/#/jobs/{job_id}")
    page.evaluate("window.__same_document = true")
    chart = page.locator("figure.chart[data-metric=loss]")
    expect(chart).to_be_visible(timeout=60_000)
    seen = [int(chart.get_attribute("data-points"))]
    for _ in range(2):
        wait_for(
            lambda: int(chart.get_attribute("data-points")) > seen[-1], 60, "a new point on screen"
        )
        seen.append(int(chart.get_attribute("data-points")))
    assert page.evaluate("window.__same_document") is True  # the page was never reloaded
    shot(page, "job-curves")
    served.wait(job_id, {"succeeded"})
    expect(chart).to_have_attribute("data-points", str(WATCHED["steps"]), timeout=20_000)


def test_a_training_run_shows_its_evaluations_on_the_curves_and_in_its_report(page, served):
    config = yaml.safe_load((REPO / "configs" / "smoke_ppo.yaml").read_text())
    config.update(iterations=4, eval_every=2, checkpoint_every=2)
    job_id = served.submit("train", config, name="smoke-evals")
    job = served.wait(job_id, {"succeeded", "failed"}, timeout=300)
    assert job["state"] == "succeeded", job["error"]
    records = served.http.get(f"/api/jobs/{job_id}/evals").json()
    assert [r["name"] for r in records] == ["iter_00000001", "final"]
    page.goto(f"{served.url}/#/jobs/{job_id}")
    chart = page.locator("figure.chart[data-metric=episode_length]")
    expect(chart.locator(".u-legend")).to_contain_text("eval length")
    best = max(r["summary"]["length"] for r in records)
    expect(page.locator("[data-stat='best eval length'] b")).to_have_text(f"{best:g}")
    page.click(".tabs a:has-text('report')")
    expect(page.locator(".eval-timeline tbody tr")).to_have_count(2)
    expect(page.locator("[data-record=final] .stats")).to_contain_text("length")
    shot(page, "report")


def test_compare_two_runs(page, served):
    a = served.submit("synthetic", {**SYNTHETIC, "steps": 30}, name="lr-small")
    b = served.submit("synthetic", {**SYNTHETIC, "steps": 30, "lr": 0.05}, name="lr-big")
    served.wait(a, {"succeeded"})
    served.wait(b, {"succeeded"})
    page.goto(f"{served.url}/#/compare?ids={a}")
    page.fill(".picker input[type=search]", "lr-big")
    page.click(f".add-run[data-job='{b}']")
    expect(page.locator(".run-chip")).to_have_count(2)
    page.select_option("select[aria-label=metric]", "loss")
    legend = page.locator("figure.chart .u-legend .u-series")
    expect(legend.filter(has_text=f"#{a} lr-small")).to_have_count(1)
    expect(legend.filter(has_text=f"#{b} lr-big")).to_have_count(1)
    row = page.locator(".diff tr", has=page.locator("td", has_text=re.compile(r"^lr$")))
    expect(row).to_contain_text("0.01")
    expect(row).to_contain_text("0.05")
    expect(page.locator(".diff td", has_text=re.compile(r"^steps$"))).to_have_count(0)  # same
    shot(page, "compare")


def test_cancel_a_job_from_the_table(page, served):
    job_id = served.submit("synthetic", {**SYNTHETIC, "steps": 100_000}, name="to-cancel")
    served.wait(job_id, {"running"})
    page.goto(f"{served.url}/#/jobs")
    row = page.locator(f"tr[data-job='{job_id}']")
    expect(row).to_have_attribute("data-state", "running")
    row.get_by_role("button", name="Cancel").click()
    expect(row).to_have_attribute("data-state", "cancelled", timeout=60_000)
    assert served.job(job_id)["state"] == "cancelled"
    shot(page, "jobs")


def test_upload_a_bad_motion_and_see_the_loaders_reason(page, served, tmp_path):
    bad = tmp_path / "broken_clip.txt"
    bad.write_text('{"Loop": "wrap", "Frames": [[0.0333, 1, 2]]}')
    page.goto(f"{served.url}/#/motions")
    page.set_input_files("#motionfile", str(bad))
    page.click(".upload button[type=submit]")
    error = page.locator(".upload-error")
    expect(error).to_be_visible()
    api = served.http.post("/api/motions", files={"file": ("broken_clip.txt", bad.read_bytes())})
    assert api.status_code == 422
    expect(error).to_have_text(api.json()["detail"])
    assert "broken_clip.txt" in error.inner_text()
    assert all(m["name"] != "broken_clip" for m in served.http.get("/api/motions").json())
    shot(page, "motions")


def canvas_image(page: Page) -> Image.Image:
    return Image.open(io.BytesIO(page.locator(".viewer-canvas canvas").screenshot())).convert("RGB")


def test_the_3d_viewer_draws_the_clip_and_follows_the_scrubber(page, served):
    page.goto(f"{served.url}/#/motions/walk")
    expect(page.locator(".viewer-canvas canvas")).to_be_visible(timeout=30_000)
    first = canvas_image(page)
    colours = first.getcolors(maxcolors=1 << 16)
    assert colours is None or len(colours) > 50, "the canvas is blank"
    figure = sum(1 for r, g, b in first.getdata() if b > 150 and r < 110)  # the blue capsules
    assert figure > 500, f"no figure drawn ({figure} blue pixels)"
    scrub = page.locator("input.scrub")
    scrub.fill(str(int(scrub.get_attribute("max")) // 2))
    expect(page.locator(".viewer-canvas")).not_to_have_attribute("data-frame", "0")
    moved = canvas_image(page)
    changed = ImageChops.difference(first, moved).convert("L").point(lambda v: v > 24 and 255)
    assert sum(1 for v in changed.getdata() if v) > 500, "scrubbing did not change the picture"
    shot(page, "viewer")


def test_a_stored_evaluation_trajectory_plays_beside_its_reference(page, served):
    """No learner writes `trajectory` into its evaluation records yet; a record in that format
    (joint positions of the walk clip, its reference half a cycle later) is played as one."""
    job_id = served.submit("synthetic", {**SYNTHETIC, "steps": 3})
    served.wait(job_id, {"succeeded"})
    walk = served.http.get("/api/motions/walk").json()
    frames = walk["frames"]
    half = len(frames) // 2
    record = {
        "length": {"mean": 20.0, "std": 0.0, "min": 20.0, "max": 20.0},
        "trajectory": {
            "fps": walk["fps"],
            "parents": walk["parents"],
            "frames": frames,
            "reference": frames[half:] + frames[:half],
        },
    }
    run_name = served.http.get(f"/api/jobs/{job_id}").json()["run_name"]
    folder = served.home / "runs" / run_name / "eval"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "final.json").write_text(json.dumps(record))
    page.goto(f"{served.url}/#/jobs/{job_id}?tab=report")
    expect(page.locator(".trajectory .legend-ghost")).to_be_visible(timeout=30_000)
    image = canvas_image(page)
    ghost = sum(1 for r, g, b in image.getdata() if r > 200 and 120 < g < 200 and b < 120)
    figure = sum(1 for r, g, b in image.getdata() if b > 150 and r < 110)
    assert ghost > 300 and figure > 300, (ghost, figure)  # both figures drawn
    shot(page, "trajectory")


def test_import_a_bvh_from_the_submit_picker_and_see_it_beside_its_source(page, served, tmp_path):
    """A BVH (the walk on the humanoid's skeleton) imported from the motion field's picker
    becomes the field's value; its page shows the report and draws the source skeleton."""
    from mimic.motion import load_motion, motion_path
    from mimic.motion.bvh_export import clip_to_bvh

    take = tmp_path / "picked_walk.bvh"
    take.write_text(clip_to_bvh(load_motion(motion_path("walk"))))
    page.goto(f"{served.url}/#/submit")
    page.select_option("#kind", "render")
    page.click(".pick-upload")
    page.set_input_files("#pickmotionfile", str(take))
    page.select_option("#pickmotion-skeleton", "humanoid")
    page.click(".nested-upload button")
    # (the server's PD-tracking check runs the physics: seconds, more on a cold start)
    expect(page.locator(".upload-done")).to_contain_text("Imported picked_walk", timeout=120_000)
    expect(page.locator("#f-motion")).to_have_value("upload:picked_walk")
    expect(page.locator("#pick-motions option[value='upload:picked_walk']")).to_have_count(1)
    shot(page, "submit_motion_import")

    page.goto(f"{served.url}/#/motions/picked_walk")
    expect(page.locator(".import-report tr[data-joint=right_knee]")).to_be_visible(timeout=30_000)
    expect(page.locator(".import-report")).to_contain_text("map humanoid")
    expect(page.locator(".import-report")).to_contain_text(re.compile(r"s to fall \(of 3 s\)"))
    expect(page.locator(".viewer .legend-ghost")).to_have_text("■ BVH source")
    image = canvas_image(page)
    source = sum(1 for r, g, b in image.getdata() if r > 200 and 120 < g < 200 and b < 120)
    figure = sum(1 for r, g, b in image.getdata() if b > 150 and r < 110)
    assert source > 300 and figure > 300, (source, figure)  # both figures drawn
    shot(page, "motion_import")


def test_the_headline_shows_the_fields_tracking_metrics(page, served):
    """Success rate and global MPJPE (mimic.learn.evaluate) beside pose error and DTW."""
    job_id = served.submit("synthetic", {**SYNTHETIC, "steps": 3})
    served.wait(job_id, {"succeeded"})
    run_name = served.http.get(f"/api/jobs/{job_id}").json()["run_name"]
    folder = served.home / "runs" / run_name / "eval"
    folder.mkdir(parents=True, exist_ok=True)
    for name, success, mpjpe in (("iter_00000001", 0.25, 80.0), ("final", 0.75, 42.5)):
        record = {
            "iteration": 1 if name != "final" else 2,
            "success": {"mean": success, "std": 0.0, "min": 0.0, "max": 1.0},
            "mpjpe_mm": {"mean": mpjpe, "std": 1.0, "min": mpjpe - 1, "max": mpjpe + 1},
        }
        (folder / f"{name}.json").write_text(json.dumps(record))
    page.goto(f"{served.url}/#/jobs/{job_id}")
    expect(page.locator("[data-stat='best success rate'] b")).to_have_text("75 %")
    expect(page.locator("[data-stat='best MPJPE mm'] b")).to_have_text("42.5")


def test_workers_page_shows_the_embedded_worker(page, served):
    page.goto(f"{served.url}/#/workers")
    row = page.locator("tr.worker-row").first
    expect(row).to_contain_text("online")
    # this machine has no CUDA device: the worker consumes the cpu queue and says what it has
    expect(row.locator(".worker-queues")).to_have_text("cpu")
    cores = len(os.sched_getaffinity(0))
    expect(row.locator(".worker-device")).to_have_text(f"cpu: {cores} cores")
    shot(page, "workers")
