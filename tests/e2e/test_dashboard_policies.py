"""The Policies page in a real Chromium against `mimiclab serve` (the fixtures of
test_dashboard.py): the controllers of policies/ with their sidecars' figures, play one and
see its clip there and on the job page it opens, evaluate one, and start a warm-started
train job and an offline study from editable drafts. Screenshots land in out/dashboard/."""

import json
import re

import yaml
from playwright.sync_api import Page, expect

from backend.testing import wait_for
from tests.e2e.test_dashboard import REPO, browser, page, served, shot

__all__ = ["browser", "page", "served"]  # the fixtures, used by name
SHIPPED = ("walk", "spinkick", "amp_walk")


def sidecar(name: str) -> dict:
    return json.loads((REPO / "policies" / f"{name}.json").read_text())


def card(page: Page, name: str):
    return page.locator(f"article.policy[data-policy='{name}']")


def figure(page: Page, name: str, label: str):
    return card(page, name).locator(f"[data-figure='{label}'] b")


def test_the_page_lists_the_policies_with_their_sidecars_figures(page, served):
    page.click("nav a:has-text('Policies')")
    expect(page.locator("h2", has_text="Policies")).to_be_visible()
    expect(page.locator("nav a.active")).to_have_text("Policies")
    for name in SHIPPED:
        expect(card(page, name)).to_be_visible()
        ev = sidecar(name)["evaluation"]
        falls = round(ev["terminated"]["mean"] * ev["episodes"])
        expect(figure(page, name, "falls")).to_have_text(f"{falls} of {ev['episodes']}")
        expect(figure(page, name, "DTW")).to_have_text(str(round(ev["dtw_cost"]["mean"])))
        success = ev.get("success")
        want = f"{round(100 * success['mean'])} %" if success else "–"
        expect(figure(page, name, "success rate")).to_have_text(want)
        mpjpe = ev.get("mpjpe_mm")
        if mpjpe:
            expect(figure(page, name, "MPJPE")).to_have_text(re.compile(r"^\d+ mm$"))
        expect(card(page, name).locator(".no-clip")).to_have_text("No clip yet: Play makes one.")
    walk = card(page, "walk")
    expect(walk.locator(".chip").first).to_have_text("ppo")
    expect(walk).to_contain_text("policy:walk")
    expect(walk).to_contain_text("mimic/HumanoidImitate-v0")
    shot(page, "policies")


def test_play_opens_the_job_on_its_clip_and_the_page_then_shows_it(page, served):
    page.goto(f"{served.url}/#/policies")
    card(page, "walk").locator("button:has-text('Play')").click()
    page.wait_for_url(re.compile(r"#/jobs/\d+$"))  # no ?tab=: the page picks it
    job_id = int(page.url.rsplit("/", 1)[1])
    expect(page.locator(".tabs a.on")).to_have_text("clips")
    job = served.job(job_id)
    assert job["kind"] == "play" and job["config"]["source"].endswith("policies/walk.pt")
    served.wait(job_id, {"succeeded"}, timeout=600)
    video = page.locator("video.clip-video")
    expect(video).to_be_visible(timeout=30_000)  # the clips tab lists the clip once it lands
    video.evaluate("v => v.play()")
    wait_for(lambda: video.evaluate("v => v.currentTime") > 0.1, 20, "the clip to play")
    shot(page, "policy_play_job")
    page.goto(f"{served.url}/#/policies")
    walk = card(page, "walk")
    expect(walk.locator("video.clip-video")).to_be_visible()
    expect(walk).to_contain_text(f"from play job #{job_id}")
    expect(card(page, "spinkick").locator(".no-clip")).to_be_visible()  # only walk was played
    listed = {p["name"]: p for p in served.http.get("/api/policies").json()}
    assert listed["walk"]["clip"]["job_id"] == job_id and listed["spinkick"]["clip"] is None
    shot(page, "policies_with_clip")


def test_evaluate_opens_the_job_on_its_report(page, served):
    page.goto(f"{served.url}/#/policies")
    card(page, "amp_walk").locator("button:has-text('Evaluate')").click()
    page.wait_for_url(re.compile(r"#/jobs/\d+$"))
    job_id = int(page.url.rsplit("/", 1)[1])
    expect(page.locator(".tabs a.on")).to_have_text("report")
    job = served.job(job_id)
    assert job["config"]["episodes"] == 16 and job["config"]["source"].endswith("amp_walk.pt")
    assert served.wait(job_id, {"succeeded", "failed"}, timeout=600)["state"] == "succeeded"
    expect(page.locator(".report-block[data-record='eval']")).to_be_visible(timeout=30_000)
    # a job of another kind still opens on its curves
    page.goto(f"{served.url}/#/jobs/{job_id}?tab=curves")
    expect(page.locator(".tabs a.on")).to_have_text("curves")


def draft_text(page: Page) -> dict:
    return yaml.safe_load(page.locator(".draft textarea").input_value())


def test_warm_start_and_offline_study_drafts_submit_what_they_show(page, served):
    page.goto(f"{served.url}/#/policies")
    card(page, "walk").locator("button:has-text('Warm-start training')").click()
    dialog = page.get_by_role("dialog", name="warm start from walk")
    expect(dialog).to_be_visible()
    job = draft_text(page)
    walk_config = sidecar("walk")["config"]
    assert job["kind"] == "train" and job["config"]["warm_start"]["policy"] == "policy:walk"
    assert (
        job["config"]["env"] == walk_config["env"] and job["config"]["algo"] == walk_config["algo"]
    )
    # a refused draft shows the API's reason and submits nothing
    before = served.http.get("/api/jobs").json()
    job["config"]["iterations"] = 0
    page.fill(".draft textarea", yaml.safe_dump(job))
    dialog.locator("button:has-text('Submit')").click()
    expect(dialog.get_by_role("alert")).to_contain_text("config.iterations")
    assert served.http.get("/api/jobs").json() == before
    shot(page, "policy_draft_refused")
    # a small version of it runs: one iteration of a few samples
    job["config"].update(iterations=1, eval_episodes=0, max_wall_time_s=None)
    job["config"]["rollout"].update(
        samples_per_iter=64, num_envs=2, num_workers=0, finish_episodes=False
    )
    page.fill(".draft textarea", yaml.safe_dump(job))
    dialog.locator("button:has-text('Submit')").click()
    page.wait_for_url(re.compile(r"#/jobs/\d+$"))
    train_id = int(page.url.rsplit("/", 1)[1])
    expect(page.locator(".tabs a.on")).to_have_text("curves")
    submitted = served.job(train_id)
    assert submitted["name"] == "warm start from walk"
    assert submitted["config"]["warm_start"]["policy"].endswith("policies/walk.pt")
    done = served.wait(train_id, {"succeeded", "failed"}, timeout=600)
    assert done["state"] == "succeeded", done["error"]

    page.goto(f"{served.url}/#/policies")
    card(page, "spinkick").locator("button:has-text('Offline study')").click()
    dialog = page.get_by_role("dialog", name="offline study from spinkick")
    study = draft_text(page)
    assert study["kind"] == "dataset" and study["config"]["behaviour"] == "policy:spinkick"
    dialog.locator("button:has-text('Cancel')").click()
    expect(dialog).to_be_hidden()
