"""What the dashboard reads beyond the core API: the searchable jobs table, the metric cursor and
a run's evaluation records (SQLite and PostgreSQL)."""

import json

from sqlalchemy import delete

from backend import lifecycle
from backend.metricstore import insert_metrics
from backend.models import MetricRollup


def add_job(svc, kind: str, config: dict, name: str | None = None, state: str = "queued") -> int:
    with svc.db.session() as s:
        job = lifecycle.create_job(s, kind, config, max_attempts=1, name=name)
        job.state = state
        s.flush()
        return job.id


def test_jobs_table_searches_filters_and_names_the_motion(service):
    walk = add_job(service, "render", {"motion": "walk", "seconds": 1.0}, "walk-clip", "succeeded")
    run = add_job(
        service,
        "train",
        {"env": {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "/x/humanoid3d_run.txt"}}},
        "run_100%",
        "running",
    )
    other = add_job(service, "synthetic", {"steps": 5}, None, "failed")

    table = service.get("/api/dashboard/jobs").json()
    assert [j["id"] for j in table["items"]] == [other, run, walk]
    assert {j["id"]: j["motion"] for j in table["items"]} == {walk: "walk", run: "run", other: None}
    assert "config" not in table["items"][0]
    assert table["counts"] == {"succeeded": 1, "running": 1, "failed": 1}
    assert table["kinds"] == ["render", "synthetic", "train"]

    def ids(**params) -> list[int]:
        return [j["id"] for j in service.get("/api/dashboard/jobs", params=params).json()["items"]]

    assert ids(q="WALK") == [walk]  # name and config text, any case
    assert ids(q="humanoid3d_run") == [run]
    assert ids(q="100%") == [run]  # % is a character here, not a wildcard
    assert ids(q="1_0") == []  # and so is _
    assert ids(q=f"#{other}") == [other]
    assert other in ids(q=str(other))  # and whatever else has that number in its text
    assert ids(state="failed") == [other]
    assert ids(kind="train") == [run]
    page = service.get("/api/dashboard/jobs", params={"limit": 1, "offset": 1}).json()
    assert [j["id"] for j in page["items"]] == [run] and page["total"] == 3
    narrowed = service.get("/api/dashboard/jobs", params={"q": "walk", "state": "failed"}).json()
    assert narrowed["items"] == [] and narrowed["counts"] == {"succeeded": 1}
    assert service.get("/api/dashboard/jobs", params={"state": "lost"}).status_code == 422


def test_metric_cursor_is_the_newest_row_id(service):
    job_id = add_job(service, "synthetic", {}, state="running")
    assert service.get(f"/api/jobs/{job_id}/metrics/cursor").json() == {"last_id": 0}
    insert_metrics(
        service.db,
        [
            {"job_id": job_id, "name": "loss", "step": k, "wall_time": 0.0, "value": 1.0}
            for k in range(5)
        ],
    )
    first = service.get(f"/api/jobs/{job_id}/metrics/cursor").json()["last_id"]
    assert first > 0
    row = {"job_id": job_id, "name": "loss", "step": 5, "wall_time": 0.0, "value": 1.0}
    insert_metrics(service.db, [row])
    assert service.get(f"/api/jobs/{job_id}/metrics/cursor").json()["last_id"] > first
    assert service.get("/api/jobs/999/metrics/cursor").status_code == 404


def test_metric_names_come_from_the_rollups(service):
    job_id = add_job(service, "synthetic", {}, state="running")
    assert service.get(f"/api/jobs/{job_id}/metric-names").json() == []
    rows = [
        {"job_id": job_id, "name": name, "step": k, "wall_time": 0.0, "value": 1.0}
        for k in (1, 5000, 9000)
        for name in ("loss", "kl", "reward/pose")
    ]
    insert_metrics(service.db, rows)
    insert_metrics(service.db, [{**rows[0], "step": 9001}])  # one more point of "loss"
    got = service.get(f"/api/jobs/{job_id}/metric-names").json()
    assert got == [
        {"name": "kl", "count": 3, "last_step": 9000},
        {"name": "loss", "count": 4, "last_step": 9001},
        {"name": "reward/pose", "count": 3, "last_step": 9000},
    ]
    with service.db.session() as s:  # what the list is read from: the widest rollups
        s.execute(delete(MetricRollup).where(MetricRollup.name == "kl"))
    assert [m["name"] for m in service.get(f"/api/jobs/{job_id}/metric-names").json()] == [
        "loss",
        "reward/pose",
    ]
    assert service.get("/api/jobs/999/metric-names").status_code == 404


def test_evaluation_records_are_read_from_the_run(service):
    job_id = add_job(service, "train", {}, state="succeeded")
    run_name = service.get(f"/api/jobs/{job_id}").json()["run_name"]
    folder = service.settings.runs_dir / run_name / "eval"
    folder.mkdir(parents=True)
    summary = {"mean": 20.0, "std": 1.0, "min": 19.0, "max": 21.0}
    (folder / "iter_00000009.json").write_text(
        json.dumps({"length": summary, "iteration": 9, "samples": 4096, "episodes": [{"a": 1}]})
    )
    (folder / "final.json").write_text(
        json.dumps({"length": {**summary, "mean": 30.0}, "iteration": 19, "samples": 8192})
    )
    (folder / "dataset.json").write_text(json.dumps({"episodes": 3, "length": summary}))
    (folder / ".final.json.tmp").write_text("{half")  # being written: not listed
    (folder / "broken.json").write_text("{not json")

    records = service.get(f"/api/jobs/{job_id}/evals").json()
    assert [(r["name"], r["iteration"], r["summary"]) for r in records] == [
        ("iter_00000009", 9, {"length": 20.0}),
        ("final", 19, {"length": 30.0}),
        ("dataset", None, {"length": 20.0}),
    ]
    whole = service.get(f"/api/jobs/{job_id}/evals/iter_00000009").json()
    assert whole["episodes"] == [{"a": 1}]
    missing = service.get(f"/api/jobs/{job_id}/evals/nope")
    assert missing.status_code == 404 and "nope" in missing.json()["detail"]
    assert service.get(f"/api/jobs/{job_id}/evals/..%2Fjob").status_code in (404, 422)
    assert service.get(f"/api/jobs/{job_id}/evals/broken").status_code == 422
    no_run = add_job(service, "train", {})
    assert service.get(f"/api/jobs/{no_run}/evals").json() == []
