"""Against `mimiclab serve`: the home refusing writes for a few
seconds (made immutable, as the probe did) costs a job one attempt, with the reason in its
events, not the job; and `/api/ready` says the home is not writable while it is not."""

import subprocess
import time

import httpx
from test_e2e_probe import Serve

from backend.testing import wait_for

RUN = {"steps": 3000, "work": 20, "checkpoint_every": 100, "rows": 256, "dim": 8, "batch": 16}


def chattr(flag: str, *paths) -> None:
    subprocess.run(["chattr", flag, *map(str, paths)], check=True)


def test_a_home_that_refuses_writes_for_a_while_costs_an_attempt(tmp_path):
    srv = Serve(tmp_path, max_attempts=3, home_retry_wait_s=60)
    runs = tmp_path / "runs"
    try:
        job_id = srv.submit(RUN)["id"]
        wait_for(
            lambda: (srv.http.get(f"/api/jobs/{job_id}").json()["checkpoint_step"] or 0) > 0,
            120,
            "a checkpoint",
        )
        (run_dir,) = runs.iterdir()
        chattr("+i", runs, run_dir)
        try:
            ready = wait_for(
                lambda: (
                    (r := httpx.get(f"{srv.url}/api/ready", timeout=10)).status_code == 503
                    and r.json()
                ),
                10,
                "readiness to see the home",
            )
            assert ready["home"].startswith("not writable: PermissionError")
            assert ready["database"] == "ok"
            time.sleep(4)  # the run fails on its next write meanwhile
        finally:
            chattr("-i", runs, run_dir)
        job = srv.wait(job_id)
        assert job["state"] == "succeeded", job
        assert job["attempts"] == 2
        events = srv.http.get(f"/api/jobs/{job_id}").json()["events"]
        requeued = [e["message"] for e in events if e["type"] == "requeued"]
        assert len(requeued) == 1 and "the home could not be written" in requeued[0]
        assert "run directory not writable" in requeued[0] or "Error" in requeued[0]
        wait_for(
            lambda: httpx.get(f"{srv.url}/api/ready", timeout=10).status_code == 200,
            10,
            "readiness back",
        )
    finally:
        srv.close()
