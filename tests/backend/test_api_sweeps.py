"""Sweeps through the API on SQLite and PostgreSQL: validated at submit (422 at
`space.<field>`, nothing stored), the first trials queued as jobs, and the driver's steps:
objectives of finished jobs, the pruned trial's running job cancelled, free places filled
up to the concurrency, the sweep finished; group curves with bootstrap bands.

The jobs' runs are played by hand through the lifecycle a worker uses (claim, metric rows,
finish), so each step's outcome is known exactly; tests/e2e/test_e2e_sweep.py runs real ones."""

import pytest
from sqlalchemy import func, select

from backend import lifecycle
from backend.metricstore import insert_metrics
from backend.models import Job, Sweep, SweepTrial
from backend.sweeps import SweepDriver

SWEEP = {
    "name": "lr",
    "base": {"kind": "synthetic", "config": {"steps": 100}},
    "space": {"lr": {"low": 0.001, "high": 0.1, "log": True, "num": 3}, "batch": [8, 16]},
    "seeds": 2,
    "objective": {"metric": "loss", "mode": "last", "direction": "min"},
    "budget": {"concurrency": 3},
    "sampler": {"type": "grid"},
    "pruner": {"type": "median", "startup_trials": 2},
}


def counts(svc) -> tuple[int, int, int]:
    with svc.db.read_session() as s:
        return tuple(
            s.scalar(select(func.count()).select_from(m)) for m in (Sweep, SweepTrial, Job)
        )


def run(svc, job_id: int, losses: dict[int, float], state: str | None = "succeeded") -> None:
    """Play job_id's run: claimed by a worker, logging `losses`, then ending in `state`."""
    with svc.db.session() as s:
        if s.get(Job, job_id).state == "queued":
            assert lifecycle.claim(s, job_id, "w1") is not None
    insert_metrics(svc.db, [{"job_id": job_id, "name": "loss", "step": k, "wall_time": k * 0.1,
                             "value": v} for k, v in losses.items()])  # fmt: skip
    if state is not None:
        with svc.db.session() as s:
            assert lifecycle.finish(s, job_id, "w1", state)


def test_submit_queues_the_first_trials_as_jobs_and_lists_them(service):
    r = service.post("/api/sweeps", json=SWEEP)
    assert r.status_code == 201, r.text
    sweep = r.json()
    assert sweep["trials_total"] == 12 and sweep["state"] == "running"  # 6 points × 2 seeds
    trials = sweep["trial_list"]
    assert [t["number"] for t in trials] == [0, 1, 2]
    assert [t["seed"] for t in trials] == [0, 1, 0]
    assert trials[0]["params"] == trials[1]["params"] == {"lr": 0.001, "batch": 8}
    for t in trials:
        job = service.get(f"/api/jobs/{t['job_id']}").json()
        assert job["state"] == "queued" and job["kind"] == "synthetic"
        assert job["config"]["lr"] == t["params"]["lr"] and job["config"]["seed"] == t["seed"]
        assert job["config"]["steps"] == 100 and job["name"] == f"lr #{t['number']}"
    listed = service.get("/api/sweeps").json()
    assert [s["id"] for s in listed] == [sweep["id"]] and listed[0]["trials"] == {"running": 3}
    assert service.get(f"/api/sweeps/{sweep['id']}").json()["spec"]["seeds"] == [0, 1]
    assert service.get("/api/sweeps/999").status_code == 404


@pytest.mark.parametrize(
    ("change", "loc"),
    [
        ({"space": {"lr": {"low": 0.01, "high": 2.0}}, "sampler": {"type": "random"},
          "budget": {"trials": 4}}, ["body", "space", "lr"]),
        ({"space": {"batch": [8, 0]}}, ["body", "space", "batch"]),
        ({"space": {"nonsense": [1, 2]}}, ["body", "space", "nonsense"]),
        ({"seeds": [-3]}, ["body", "seeds"]),
        ({"base": {"kind": "synthetic", "config": {"steps": -1}}},
         ["body", "base", "config", "steps"]),
        ({"base": {"kind": "nope", "config": {}}}, ["body", "base", "kind"]),
        ({"sampler": {"type": "annealing"}}, ["body", "sampler", "type"]),
    ],
)  # fmt: skip
def test_a_bad_sweep_is_a_422_at_its_field_and_stores_nothing(service, change, loc):
    r = service.post("/api/sweeps", json={**SWEEP, **change})
    assert r.status_code == 422, r.text
    assert loc in [e["loc"] for e in r.json()["detail"]], r.json()
    assert counts(service) == (0, 0, 0)


def test_the_driver_records_prunes_fills_and_finishes(service):
    sweep_id = service.post("/api/sweeps", json=SWEEP).json()["id"]
    driver = SweepDriver(service.settings, service.db, service.queue)
    jobs = [t["job_id"] for t in service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"]]
    run(service, jobs[0], {10: 2.0, 20: 1.0})
    run(service, jobs[1], {10: 3.0, 20: 2.0})
    run(service, jobs[2], {10: 50.0}, state=None)  # still running, far behind at step 10
    driver.tick()
    detail = service.get(f"/api/sweeps/{sweep_id}").json()
    by = {t["number"]: t for t in detail["trial_list"]}
    assert by[0]["state"] == "complete" and by[0]["value"] == 1.0
    assert by[1]["value"] == 2.0 and detail["best"]["number"] == 0
    assert by[2]["state"] == "pruned" and by[2]["pruned_step"] == 10
    pruned_job = service.get(f"/api/jobs/{jobs[2]}").json()
    assert pruned_job["cancel_requested"] and pruned_job["state"] == "running"
    assert "pruned" in [e["type"] for e in pruned_job["events"]]
    # two places were free (the pruned run holds its place until it has stopped)
    assert sorted(by) == [0, 1, 2, 3, 4]
    assert all(by[n]["job_state"] == "queued" for n in (3, 4))
    with service.db.session() as s:  # the worker stops the run at a checkpoint
        assert lifecycle.finish(s, jobs[2], "w1", "cancelled")
    driver.tick()
    assert len(service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"]) == 6
    for n in range(3, 12):
        driver.tick()
        trial = {
            t["number"]: t for t in service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"]
        }
        run(service, trial[n]["job_id"], {10: 1.0 + n, 20: 0.5 + n / 100})
    driver.tick()
    done = service.get(f"/api/sweeps/{sweep_id}").json()
    assert done["state"] == "finished" and done["finished_at"] is not None
    assert done["trials"] == {"complete": 11, "pruned": 1}
    numbers = [t["number"] for t in done["trial_list"]]
    assert numbers == list(range(12)) and len({t["job_id"] for t in done["trial_list"]}) == 12
    assert set(done["importances"]) == {"lr", "batch"}
    driver.tick()  # a finished sweep makes nothing more
    assert counts(service) == (1, 12, 12)


def test_a_failed_job_fails_its_trial_and_cancel_stops_the_rest(service):
    sweep_id = service.post("/api/sweeps", json=SWEEP).json()["id"]
    jobs = [t["job_id"] for t in service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"]]
    run(service, jobs[0], {}, state="failed")
    SweepDriver(service.settings, service.db, service.queue).tick()
    trials = service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"]
    assert trials[0]["state"] == "failed"
    r = service.post(f"/api/sweeps/{sweep_id}/cancel")
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    for t in service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"][1:]:
        assert t["job_state"] == "cancelled"  # queued jobs are cancelled at once
    assert service.post(f"/api/sweeps/{sweep_id}/cancel").status_code == 409


def test_group_curves_are_the_mean_of_the_seeds_with_a_band(service):
    sweep_id = service.post("/api/sweeps", json=SWEEP).json()["id"]
    jobs = [t["job_id"] for t in service.get(f"/api/sweeps/{sweep_id}").json()["trial_list"]]
    run(service, jobs[0], {k: 1.0 for k in range(1, 11)})
    run(service, jobs[1], {k: 3.0 for k in range(1, 11)})
    groups = service.get(f"/api/sweeps/{sweep_id}/groups", params={"points": 5}).json()
    first = next(g for g in groups if g["job_ids"] == jobs[:2])
    assert first["runs"] == 2 and first["x"] == [1.0, 3.25, 5.5, 7.75, 10.0]
    assert first["center"] == [2.0] * 5
    assert all(lo == 1.0 and hi == 3.0 for lo, hi in zip(first["low"], first["high"], strict=True))
    ad_hoc = service.get(
        "/api/groups/curve",
        params={"job_ids": f"{jobs[0]},{jobs[1]}", "metric": "loss", "points": 3},
    ).json()
    assert ad_hoc["center"] == [2.0] * 3 and ad_hoc["runs"] == 2
    r = service.get("/api/groups/curve", params={"job_ids": "1,x", "metric": "loss"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "job_ids"]
    r = service.get("/api/groups/curve", params={"job_ids": "99999", "metric": "loss"})
    assert r.status_code == 422 and "99999" in r.text
    # against samples: each run's `samples` metric at the metric's steps (100 and 300 a step)
    for job, per_step in zip(jobs[:2], (100, 300), strict=True):
        insert_metrics(service.db, [{"job_id": job, "name": "samples", "step": k,
                                     "wall_time": k * 0.1, "value": per_step * k}
                                    for k in range(1, 11)])  # fmt: skip
    by_samples = service.get(
        "/api/groups/curve",
        params={"job_ids": f"{jobs[0]},{jobs[1]}", "metric": "loss", "x": "samples", "points": 3},
    ).json()
    # the grid spans what both runs cover: 300 samples (the slower run's step 3) to 1000
    assert by_samples["x"] == [300.0, 650.0, 1000.0] and by_samples["center"] == [2.0] * 3
    r = service.get(
        "/api/groups/curve",
        params={"job_ids": f"{jobs[0]},{jobs[2]}", "metric": "loss", "x": "samples"},
    )
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "x"]
    assert f"job {jobs[2]} logs no 'samples' metric" in r.text


def test_optunas_own_storage_cannot_share_the_service_database(tmp_path):
    """Why the sweep's state is in its own tables (docs/sweeps.md): Optuna's RDB storage reads
    the service's alembic_version as its own schema's and refuses the database."""
    import optuna

    from backend.db import Database

    url = f"sqlite:///{tmp_path / 'service.db'}"
    Database(url).migrate()
    with pytest.raises(RuntimeError, match="no longer compatible with the table schema"):
        optuna.storages.RDBStorage(url)
