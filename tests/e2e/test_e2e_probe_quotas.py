"""Against `mimiclab serve`: a job that floods its run directory or
the database fails naming the quota it passed, and a cancel lands at once while the
supervisor has a flood of checkpoints to store."""

import sqlite3
import time

import pytest
from test_e2e_probe import Serve

from backend.testing import wait_for

# about 32 kB a checkpoint, one every step: what the probe flooded 1 GB with
FLOOD = {"steps": 10_000_000, "work": 1, "checkpoint_every": 1, "rows": 8, "dim": 4096, "batch": 1}
QUIET = {"steps": 10_000_000, "work": 1, "checkpoint_every": 10_000_000, "rows": 8, "dim": 4}


@pytest.mark.parametrize(
    ("knobs", "config", "named"),
    [
        ({}, FLOOD, "job_max_checkpoints_per_min = 60"),
        ({"job_max_metric_rows": 5000}, QUIET, "more than 5,000 metric rows (job_max_metric_rows)"),
        (
            {"job_max_run_dir_mb": 2, "job_max_checkpoints_per_min": 0},
            FLOOD,
            "more than job_max_run_dir_mb = 2",
        ),
    ],
)
def test_a_job_over_a_quota_fails_naming_it(tmp_path, knobs, config, named):
    srv = Serve(tmp_path, **knobs)
    try:
        job = srv.wait(srv.submit(config)["id"])
        assert job["state"] == "failed", job
        assert named in job["error"] and "quota exceeded" in job["error"]
        assert job["attempts"] == 1  # not re-queued: it would only pass it again
        if "job_max_metric_rows" in knobs:  # stored up to the quota, none past it
            with sqlite3.connect(tmp_path / "mimiclab.db") as conn:
                (stored,) = conn.execute(
                    "SELECT count(*) FROM metrics WHERE job_id = ?", (job["id"],)
                ).fetchone()
            assert stored == knobs["job_max_metric_rows"]
        # the worker is free again: the next job runs to its end
        small = {"steps": 20, "work": 1, "checkpoint_every": 10, "rows": 8, "dim": 4}
        assert srv.wait(srv.submit(small)["id"])["state"] == "succeeded"
    finally:
        srv.close()


def test_a_cancel_lands_while_checkpoints_flood_in(tmp_path):
    # no rate quota here: the supervisor has more checkpoints to store than it can keep up with
    srv = Serve(tmp_path, job_max_checkpoints_per_min=0, heartbeat_stale_s=6)
    try:
        job_id = srv.submit(FLOOD)["id"]
        wait_for(
            lambda: (srv.http.get(f"/api/jobs/{job_id}").json()["checkpoint_step"] or 0) > 200,
            120,
            "the flood to be under way",
        )
        time.sleep(10)  # long enough for a backlog, and longer than a stale heartbeat
        assert srv.http.get(f"/api/jobs/{job_id}").json()["state"] == "running"
        assert srv.http.post(f"/api/jobs/{job_id}/cancel").status_code == 200
        job = srv.wait(job_id)
        # cancelled, not lost: before, the backlog's ingest starved the heartbeat and the job
        # failed as "worker lost" after its attempts, its cancel ~75 s after it was asked
        assert job["state"] == "cancelled" and job["attempts"] == 1, job
        # the cancel did not wait for the backlog: far fewer checkpoints stored than written
        with sqlite3.connect(tmp_path / "mimiclab.db") as conn:
            (stored,) = conn.execute(
                "SELECT count(*) FROM checkpoints WHERE job_id = ?", (job_id,)
            ).fetchone()
        written = len(list((tmp_path / "runs" / job["run_name"]).glob("checkpoints/ckpt_*")))
        assert stored < written, (stored, written)
    finally:
        srv.close()
