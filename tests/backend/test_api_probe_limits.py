"""Submit-time bounds on what one job may ask for: a train job asking for more env worker
processes than the (embedded) worker's cores is 422 at the field, and the offline stages
whose sizes alone cannot fit the job memory limit are 422 at the field that sets the most.
Nothing is stored for any of them."""

import os

import pytest
from sqlalchemy import func, select

from backend.models import Job

DATASET = {"dataset": "d.pt"}
WIDE = [16_384] * 8


def jobs(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(Job.id)))


def test_more_env_workers_than_cores_is_422_embedded(sqlite_service):
    cores = len(os.sched_getaffinity(0))
    rollout = {"num_envs": cores + 1, "num_workers": cores + 1}
    r = sqlite_service.post("/api/jobs", {"kind": "train", "config": {"rollout": rollout}})
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "config", "rollout", "num_workers"]
    assert f"more than the {cores} CPU cores" in err["msg"]
    assert jobs(sqlite_service) == 0
    rollout = {"num_envs": cores, "num_workers": cores}
    r = sqlite_service.post("/api/jobs", {"kind": "train", "config": {"rollout": rollout}})
    assert r.status_code == 201, r.text


@pytest.mark.parametrize(
    ("kind", "config", "loc"),
    [
        ("dynamics", {**DATASET, "hidden": WIDE}, ["hidden"]),
        ("dynamics", {**DATASET, "batch_size": 1 << 20, "hidden": [8192] * 4}, ["batch_size"]),
        ("bc", {**DATASET, "policy": {"hidden": WIDE}}, ["policy", "hidden"]),
        (
            "milo",
            {**DATASET, "dynamics": "e.pt", "samples_per_iter": 1 << 20,
             "policy": {"hidden": [16_384] * 2}},
            ["samples_per_iter"],
        ),
        (
            "milo",
            {**DATASET, "dynamics": "e.pt", "discriminator": {"kind": "neural", "hidden": WIDE}},
            ["discriminator", "hidden"],
        ),
    ],
)  # fmt: skip
def test_an_offline_stage_over_the_job_memory_limit_is_422(sqlite_service, kind, config, loc):
    r = sqlite_service.post("/api/jobs", {"kind": kind, "config": config})
    assert r.status_code == 422, r.text
    err = r.json()["detail"][0]
    assert err["loc"] == ["body", "config", *loc]
    assert "over the job memory limit of 8,192 MiB" in err["msg"]
    assert jobs(sqlite_service) == 0
