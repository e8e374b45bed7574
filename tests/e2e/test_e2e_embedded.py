"""`mimiclab serve` on embedded defaults (SQLite + filesystem transport, one worker): the
README's run path, used over HTTP and through the `mimiclab` client, as a person would."""

import signal
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
import torch
import yaml

from backend.testing import (
    SYNTHETIC,
    Proc,
    free_port,
    processes_mentioning,
    processes_with_env,
    service_env,
    wait_for,
)

REPO = Path(__file__).resolve().parents[2]
MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]


class Served:
    def __init__(self, home: Path):
        self.home, self.port = home, free_port()
        self.env = service_env(home, None, None, port=self.port)
        self.proc = Proc([*MIMICLAB, "serve"], self.env, home / "serve.log")
        self.url = f"http://127.0.0.1:{self.port}"
        wait_for(self._up, 60, "mimiclab serve to answer", every=0.2)
        out = subprocess.run(
            [*MIMICLAB, "token", "create", "--name", "e2e"],
            env=self.env,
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

    def submit(self, kind: str, config: dict) -> int:
        r = self.http.post("/api/jobs", json={"kind": kind, "config": config})
        assert r.status_code == 201, r.text
        return r.json()["id"]

    def wait(self, job_id: int, states: set[str], timeout: float = 120) -> dict:
        try:
            return wait_for(
                lambda: (j := self.http.get(f"/api/jobs/{job_id}").json())["state"] in states and j,
                timeout,
                f"job {job_id} to reach {states}",
                every=0.1,
            )
        except TimeoutError:
            raise AssertionError(self.proc.tail(60)) from None


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    server = Served(tmp_path_factory.mktemp("serve"))
    yield server
    server.http.close()
    server.proc.stop(60)
    assert server.proc.popen.returncode == 128 + signal.SIGTERM  # stopped, not killed
    assert not processes_mentioning(str(server.home / "runs")), "runs left behind"
    assert not processes_with_env(f"MIMICLAB_HOME={server.home}"), "worker left behind"


def test_token_is_needed_and_printed_as_the_last_line(served):
    assert served.token.startswith("mlt_")
    assert httpx.get(f"{served.url}/api/jobs").status_code == 401
    assert served.http.get("/api/jobs").status_code == 200
    page = httpx.get(f"{served.url}/")
    assert page.status_code == 200 and "MimicLab" in page.text


def test_render_job_end_to_end_with_clip_ranges(served):
    job_id = served.submit("render", {"motion": "walk", "seconds": 1, "width": 64, "height": 64})
    job = served.wait(job_id, {"succeeded", "failed"})
    assert job["state"] == "succeeded", job
    assert job["progress"] == {"done": 30.0, "total": 30.0, "unit": "frames", "fraction": 1.0}
    (clip,) = served.http.get(f"/api/jobs/{job_id}/clips").json()
    full = served.http.get(clip["video_url"]).content
    part = served.http.get(clip["video_url"], headers={"Range": "bytes=0-15"})
    assert part.status_code == 206 and part.content == full[:16] and full[4:8] == b"ftyp"
    poster = served.http.get(clip["poster_url"])
    assert poster.headers["content-type"] == "image/png" and poster.content[:4] == b"\x89PNG"


def test_cancel_mid_run_checkpoints_and_leaves_no_process(served):
    job_id = served.submit("synthetic", {**SYNTHETIC, "steps": 100_000})
    served.wait(job_id, {"running"})
    wait_for(
        lambda: served.http.get(f"/api/jobs/{job_id}").json()["checkpoint_step"],
        60,
        "a first checkpoint",
    )
    r = served.http.post(f"/api/jobs/{job_id}/cancel")
    assert r.status_code == 200 and r.json()["cancel_requested"]
    job = served.wait(job_id, {"cancelled", "failed", "succeeded"})
    assert job["state"] == "cancelled", job
    last = served.http.get(f"/api/jobs/{job_id}/metric-names").json()[0]["last_step"]
    ckpts = served.http.get(f"/api/jobs/{job_id}/checkpoints").json()
    assert ckpts[-1]["step"] == last  # written on the way out, at the last logged step
    assert last % SYNTHETIC["checkpoint_every"] != 0 or len(ckpts) >= 1
    assert f"stopped at checkpoint step {last}" in job["events"][-1]["message"]
    run_dir = served.home / "runs" / job["run_name"]
    state = torch.load(run_dir / "checkpoints" / ckpts[-1]["filename"], weights_only=True)
    assert state["step"] == last
    assert not processes_mentioning(str(run_dir))


def test_client_submits_follows_and_downloads(served, tmp_path):
    spec = tmp_path / "job.yaml"
    spec.write_text(yaml.safe_dump({"kind": "synthetic", "config": {**SYNTHETIC, "steps": 30}}))
    env = {**served.env, "MIMICLAB_TOKEN": served.token}
    out = subprocess.run(
        [*MIMICLAB, "submit", str(spec), "--follow", "--download", str(tmp_path / "dl")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert sum(" loss = " in line for line in lines) == 30
    job_id = int(lines[0].split()[1])
    assert f"job {job_id}: succeeded" in lines
    assert (tmp_path / "dl" / "checkpoints" / "ckpt_00000030.pt").exists()
    assert yaml.safe_load((tmp_path / "dl" / "job.json").read_text())["state"] == "succeeded"


def test_tiny_train_job_runs_through_the_service(served):
    config = yaml.safe_load((REPO / "configs" / "smoke_ppo.yaml").read_text())
    job_id = served.submit("train", config)
    job = served.wait(job_id, {"succeeded", "failed"}, timeout=300)
    assert job["state"] == "succeeded", job["error"]
    names = {m["name"] for m in served.http.get(f"/api/jobs/{job_id}/metric-names").json()}
    assert names, "a training run logs metrics"
    ckpts = served.http.get(f"/api/jobs/{job_id}/checkpoints").json()
    assert ckpts
    # the worker rendered an evaluation clip of (at least) the final checkpoint
    clips = {c["name"]: c for c in served.http.get(f"/api/jobs/{job_id}/clips").json()}
    final = f"eval_{ckpts[-1]['step']:08d}"
    assert final in clips, clips
    video = served.http.get(clips[final]["video_url"]).content
    assert video[4:8] == b"ftyp" and clips[final]["poster_url"]
    # and an evaluate job of that run, by reference to the job
    ev = served.submit("evaluate", {"source": f"job:{job_id}", "episodes": 1})
    job = served.wait(ev, {"succeeded", "failed"}, timeout=300)
    assert job["state"] == "succeeded", job["error"]
    assert job["result"]["checkpoint"].endswith(f"{ckpts[-1]['id']}.pt")


def test_render_of_an_uploaded_motion(served):
    text = (REPO / "motions" / "humanoid3d_jump.txt").read_bytes()
    r = served.http.post("/api/motions", files={"file": ("e2ejump.txt", text)})
    assert r.status_code == 201, r.text
    job_id = served.submit(
        "render", {"motion": "upload:e2ejump", "seconds": 0.5, "width": 32, "height": 32}
    )
    job = served.wait(job_id, {"succeeded", "failed"})
    assert job["state"] == "succeeded", job["error"]
    assert len(served.http.get(f"/api/jobs/{job_id}/clips").json()) == 1


def test_a_failing_run_is_failed_with_its_reason(served, tmp_path):
    bad = tmp_path / "notaclip.txt"
    bad.write_text("this is not a motion clip")
    job_id = served.submit("render", {"motion": str(bad), "seconds": 0.5})
    job = served.wait(job_id, {"succeeded", "failed"})
    assert job["state"] == "failed" and job["attempts"] == 1
    # a clip that does not load is a config error of the run (exit 2), naming field and file
    assert job["error"].startswith("configuration rejected: job config error in motion")
    assert "notaclip.txt" in job["error"] and "not JSON" in job["error"]
    assert job["events"][-1]["type"] == "failed"
