"""Redis + PostgreSQL: jobs run through Celery; a worker killed with -9 mid-job is replaced
and the job completes from its checkpoint with every metric step exactly once."""

import numpy as np
from sqlalchemy import func, select

from backend.models import Metric
from backend.testing import SYNTHETIC, processes_mentioning, wait_for
from mimic.jobs.runner import JobContext
from mimic.jobs.synthetic import SyntheticConfig, run
from mimic.runs.rundir import RunDir


def metric_steps(stack, job_id: int, name: str = "loss") -> list[int]:
    with stack.db.session() as s:
        return list(
            s.scalars(
                select(Metric.step)
                .where(Metric.job_id == job_id, Metric.name == name)
                .order_by(Metric.step)
            )
        )


def test_render_and_synthetic_succeed(redis_pg_stack):
    stack = redis_pg_stack
    stack.start_worker()
    render = stack.submit("render", {"motion": "walk", "seconds": 1, "width": 64, "height": 64})
    synth = stack.submit("synthetic", {**SYNTHETIC, "steps": 60})
    job = stack.wait_state(render, {"succeeded", "failed"})
    assert job["state"] == "succeeded", job
    (clip,) = stack.client.get(f"/api/jobs/{render}/clips", headers=stack.auth).json()
    video = stack.client.get(clip["video_url"], headers=stack.auth).content
    assert video[4:8] == b"ftyp" and len(video) == clip["size"]
    assert stack.wait_state(synth, {"succeeded", "failed"})["state"] == "succeeded"
    assert metric_steps(stack, synth) == list(range(1, 61))
    workers = stack.client.get("/api/workers", headers=stack.auth).json()
    assert [w["state"] for w in workers] == ["online"]


def test_worker_killed_mid_job_resumes_from_checkpoint(redis_pg_stack, tmp_path):
    stack = redis_pg_stack
    first = stack.start_worker()
    job_id = stack.submit("synthetic", SYNTHETIC)
    stack.wait_state(job_id, {"running"})
    stack.wait_checkpoint(job_id)
    first.kill()  # SIGKILL to the worker's main process and its pool child
    run_dir = str(stack.home / "runs" / stack.job(job_id)["run_name"])
    # the run gets SIGTERM as its supervisor dies, checkpoints and exits
    wait_for(lambda: not processes_mentioning(run_dir), 30, "the orphaned run to exit")
    stack.start_worker()
    job = stack.wait_state(job_id, {"succeeded", "failed"})
    assert job["state"] == "succeeded", job
    assert job["attempts"] == 2
    types = [e["type"] for e in job["events"]]
    assert types[:2] == ["submitted", "started"] and "requeued" in types and "resumed" in types
    resumed = next(e for e in job["events"] if e["type"] == "resumed")
    assert 0 < int(resumed["message"].split()[-1]) < SYNTHETIC["steps"]
    for name in ("loss", "grad_norm"):
        assert metric_steps(stack, job_id, name) == list(range(1, SYNTHETIC["steps"] + 1))
    with stack.db.session() as s:
        got = s.scalars(
            select(Metric.value)
            .where(Metric.job_id == job_id, Metric.name == "loss")
            .order_by(Metric.step)
        ).all()
        assert s.scalar(select(func.count(Metric.id)).where(Metric.job_id == job_id)) == 2000
    # the resumed run reproduces the uninterrupted one exactly
    reference = RunDir(tmp_path / "reference")
    run(SyntheticConfig(**SYNTHETIC), JobContext(reference))
    assert np.array_equal(got, [r["loss"] for r in reference.read_metrics()])


def test_worker_shutdown_checkpoints_and_requeues_the_running_job(redis_pg_stack):
    stack = redis_pg_stack
    first = stack.start_worker()
    job_id = stack.submit("synthetic", SYNTHETIC)
    stack.wait_state(job_id, {"running"})
    stack.wait_checkpoint(job_id)
    first.stop(timeout=60)  # SIGTERM: Celery's warm shutdown
    assert first.popen.returncode == 0, first.tail()
    job = stack.job(job_id)
    assert job["state"] == "queued", job
    requeued = [e for e in job["events"] if e["type"] == "requeued"]
    assert requeued and "worker stopping" in requeued[-1]["message"]
    assert not processes_mentioning(str(stack.home / "runs" / job["run_name"]))
    stack.start_worker()
    job = stack.wait_state(job_id, {"succeeded", "failed"})
    assert job["state"] == "succeeded" and job["attempts"] == 2, job
    assert metric_steps(stack, job_id) == list(range(1, SYNTHETIC["steps"] + 1))
