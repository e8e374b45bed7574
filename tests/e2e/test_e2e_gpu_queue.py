"""Jobs that ask for CUDA go to the gpu queue: a CPU worker never takes them, a
worker started for the gpu queue does. This machine has no GPU, so that run then fails,
saying so: the routing is what is tested, on real Redis, PostgreSQL and worker processes."""

from pathlib import Path

import yaml

from backend.testing import SYNTHETIC, start_worker

REPO = Path(__file__).resolve().parents[2]

TERMINAL = {"succeeded", "failed", "cancelled"}


def test_a_cuda_job_waits_for_a_gpu_worker(redis_pg_stack):
    stack = redis_pg_stack
    stack.start_worker()  # no CUDA here: it consumes the cpu queue only
    config = yaml.safe_load((REPO / "configs" / "smoke_ppo.yaml").read_text())
    gpu_job = stack.submit("train", {**config, "device": "cuda"})
    cpu_job = stack.submit("synthetic", {**SYNTHETIC, "steps": 20})
    assert stack.wait_state(cpu_job, TERMINAL)["state"] == "succeeded"
    assert stack.job(gpu_job)["state"] == "queued"  # submitted first, still not taken
    gpu = start_worker(
        {**stack.env, "MIMICLAB_WORKER_QUEUES": '["gpu"]'}, stack.home / "gpu-worker.log"
    )
    stack.workers.append(gpu)
    job = stack.wait_state(gpu_job, TERMINAL)
    assert job["worker_id"].startswith(f"mimiclab-{gpu.pid}@"), job["worker_id"]
    assert job["state"] == "failed" and "CUDA" in job["error"], job
    workers = {w["id"]: w for w in stack.client.get("/api/workers", headers=stack.auth).json()}
    assert workers[job["worker_id"]]["queues"] == ["gpu"]
    assert workers[job["worker_id"]]["device"] == "cuda: none visible"
    cpu_worker = next(w for w in workers.values() if w["id"] != job["worker_id"])
    assert cpu_worker["queues"] == ["cpu"] and cpu_worker["device"].startswith("cpu: ")
    assert cpu_worker["memory_bytes"] > 0
