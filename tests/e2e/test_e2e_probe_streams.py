"""The service probe's live-stream cases against `mimiclab serve` with its
worker and a running job: a token holds a bounded number of streams, and `mimiclab token
revoke` closes the token's open streams while the job runs on."""

import subprocess

import httpx
from test_e2e_probe import MIMICLAB, Serve

from backend.testing import SseFollower, wait_for

LONG = {"steps": 200_000, "work": 5, "checkpoint_every": 1000, "rows": 64, "dim": 8, "batch": 16}


def test_the_stream_cap_and_revocation_with_a_running_job(tmp_path):
    srv = Serve(tmp_path, sse_max_streams_per_token=2, sse_keepalive_s=0.5)
    try:
        job_id = srv.submit(LONG)["id"]
        wait_for(
            lambda: srv.http.get(f"/api/jobs/{job_id}").json()["state"] == "running",
            120,
            "the job to run",
            every=0.2,
        )
        streams = [SseFollower(srv.url, srv.token, job_id) for _ in range(2)]
        wait_for(lambda: all(len(f.steps()) > 5 for f in streams), 120, "metrics on both")
        third = SseFollower(srv.url, srv.token, job_id)
        assert third.opened.wait(30) and third.status == 429 and third.retry_after
        revoke = subprocess.run(
            [*MIMICLAB, "token", "revoke", srv.token[:10]],
            env=srv.env,
            capture_output=True,
            text=True,
        )
        assert revoke.returncode == 0, revoke.stderr
        for f in streams:
            assert f.ended.wait(30), "a revoked token's stream is still open"
            assert "end" not in f.kinds() and not f.cut  # closed by the server, cleanly
        other = subprocess.run(
            [*MIMICLAB, "token", "create", "--name", "other"],
            env=srv.env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()[-1]
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            job = c.get(f"/api/jobs/{job_id}", headers={"Authorization": f"Bearer {other}"})
            assert job.json()["state"] == "running"  # the streams ended, not the job
            again = c.get(
                f"/api/jobs/{job_id}/metrics/stream",
                headers={"Authorization": f"Bearer {srv.token}"},
            )
            assert again.status_code == 401
    finally:
        srv.close()
