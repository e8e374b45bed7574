"""Metric queries are downsampled in the database to at most max_points per series; the SSE
stream delivers rows live, keyed by row id, and resumes exactly after Last-Event-ID."""

import json
import threading
import time

import numpy as np
from sqlalchemy import text, update

from backend import lifecycle
from backend.metricstore import ROLLUP_WIDTHS, forget_metrics_after, insert_metrics
from backend.models import Job


def make_job(svc, state: str = "running") -> int:
    with svc.db.session() as s:
        job = lifecycle.create_job(s, "synthetic", {}, max_attempts=1)
        job.state = state
        s.flush()
        return job.id


def rows(job_id, steps, name="loss", f=lambda k: float(k)):
    return [
        {"job_id": job_id, "name": name, "step": int(k), "wall_time": k / 10, "value": f(k)}
        for k in steps
    ]


def check_buckets(series, steps, values) -> None:
    """Points are runs of consecutive rows in step order, n rows each: their stats must be
    exactly those of the rows they cover."""
    i = 0
    for k, n in enumerate(series["n"]):
        v, st = values[i : i + n], steps[i : i + n]
        assert np.isclose(series["value"][k], v.mean()), k
        assert series["min"][k] == v.min() and series["max"][k] == v.max(), k
        assert np.isclose(series["step"][k], st.mean()), k
        i += n
    assert i == len(values) == series["count"]


def query(svc, job_id, **params):
    r = svc.get(f"/api/jobs/{job_id}/metrics", params={"names": "loss", **params})
    assert r.status_code == 200, r.text
    return r.json()["series"][0]


def test_query_downsamples_to_max_points_with_exact_bucket_stats(service):
    job_id = make_job(service)
    steps = np.arange(1, 20_001)
    values = np.sin(steps / 300.0) * 5 + steps / 1000.0
    insert_metrics(service.db, rows(job_id, steps, f=lambda k: float(values[k - 1])))
    insert_metrics(service.db, rows(job_id, range(1, 51), name="reward"))
    for params, sel in [
        ({"max_points": 100}, slice(None)),  # from the rollups
        ({"max_points": 1000}, slice(None)),  # from the raw rows (span < 64 * max_points)
        ({"max_points": 50, "start": 1001, "end": 9500}, slice(1000, 9500)),  # ragged ends
        ({"max_points": 7, "start": 33, "end": 19_999}, slice(32, 19_999)),
    ]:
        series = query(service, job_id, **params)
        assert series["downsampled"] and 0 < len(series["value"]) <= params["max_points"]
        check_buckets(series, steps[sel], values[sel])
    raw = query(service, job_id, start=101, end=150)
    assert not raw["downsampled"] and raw["step"] == list(range(101, 151))
    assert np.allclose(raw["value"], values[100:150])
    # every series when names is left out; max_points is bounded
    names = [s["name"] for s in service.get(f"/api/jobs/{job_id}/metrics").json()["series"]]
    assert names == ["loss", "reward"]
    counts = service.get(f"/api/jobs/{job_id}/metric-names").json()
    assert counts == [
        {"name": "loss", "count": 20_000, "last_step": 20_000},
        {"name": "reward", "count": 50, "last_step": 50},
    ]
    bad = service.get(f"/api/jobs/{job_id}/metrics", params={"max_points": 0})
    assert bad.status_code == 422


def test_rollups_follow_a_resume_that_rewrites_steps(service):
    job_id = make_job(service)
    insert_metrics(service.db, rows(job_id, range(1, 10_001)))
    with service.db.session() as s:
        assert forget_metrics_after(s, job_id, 5000) == 5000
    insert_metrics(service.db, rows(job_id, range(5001, 10_001), f=lambda k: -float(k)))
    steps = np.arange(1, 10_001)
    values = np.where(steps <= 5000, steps, -steps).astype(float)
    check_buckets(query(service, job_id, max_points=100), steps, values)
    with service.db.session() as s:  # the rollups equal a recount from the rows
        stored = s.execute(
            text(
                "SELECT width, bucket, count, sum_value, min_value, max_value"
                " FROM metric_rollups WHERE job_id = :j ORDER BY width, bucket"
            ),
            {"j": job_id},
        ).all()
    expected = []
    for w in ROLLUP_WIDTHS:
        for b in sorted(set(steps // w)):
            v = values[steps // w == b]
            expected.append((w, b, len(v), v.sum(), v.min(), v.max()))
    assert [tuple(r) for r in stored] == expected


def test_duplicate_steps_are_stored_once(service):
    job_id = make_job(service)
    insert_metrics(service.db, rows(job_id, range(1, 11)))
    insert_metrics(service.db, rows(job_id, range(5, 16), f=lambda k: -1.0))
    (series,) = service.get(f"/api/jobs/{job_id}/metrics").json()["series"]
    assert series["step"] == list(range(1, 16))
    assert series["value"][:10] == [float(k) for k in range(1, 11)]  # first write kept


def read_events(response) -> list[tuple[str, str | None, dict]]:
    events, event, ident, data = [], None, None, ""
    for line in response.iter_lines():
        if line == "":
            if data:
                events.append((event, ident, json.loads(data)))
                if event == "end":
                    break
            event, ident, data = None, None, ""
        elif line.startswith("event: "):
            event = line[7:]
        elif line.startswith("id: "):
            ident = line[4:]
        elif line.startswith("data: "):
            data += line[6:]
    return events


def test_stream_of_a_finished_job_and_resume_after_last_event_id(service):
    job_id = make_job(service, "succeeded")
    insert_metrics(service.db, rows(job_id, range(1, 21)))
    with service.client.stream(
        "GET", f"/api/jobs/{job_id}/metrics/stream", headers=service.auth
    ) as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        events = read_events(r)
    metrics = [e for e in events if e[0] == "metric"]
    assert [m[2]["step"] for m in metrics] == list(range(1, 21))
    assert events[-1][0] == "end"
    ids = [int(m[1]) for m in metrics]
    assert ids == sorted(ids)
    with service.client.stream(
        "GET",
        f"/api/jobs/{job_id}/metrics/stream",
        headers={**service.auth, "Last-Event-ID": str(ids[11])},
    ) as r:
        again = [e for e in read_events(r) if e[0] == "metric"]
    assert [m[2]["step"] for m in again] == list(range(13, 21))


def test_stream_delivers_rows_written_while_it_is_open(service):
    job_id = make_job(service, "running")

    def writer():
        for k in range(1, 31, 10):
            time.sleep(0.3)
            insert_metrics(service.db, rows(job_id, range(k, k + 10)))
        time.sleep(0.3)
        with service.db.session() as s:
            s.execute(update(Job).where(Job.id == job_id).values(state="succeeded"))

    t = threading.Thread(target=writer)
    t.start()
    with service.client.stream(
        "GET", f"/api/jobs/{job_id}/metrics/stream", params={"names": "loss"}, headers=service.auth
    ) as r:
        events = read_events(r)
    t.join()
    assert [e[2]["state"] for e in events if e[0] == "state"] == ["running", "succeeded"]
    assert [e[2]["step"] for e in events if e[0] == "metric"] == list(range(1, 31))


def test_a_quiet_stream_sends_keep_alive_comments(sqlite_service):
    svc = sqlite_service
    svc.settings.sse_keepalive_s = 0.3
    job_id = make_job(svc, "running")
    lines = []
    with svc.client.stream("GET", f"/api/jobs/{job_id}/metrics/stream", headers=svc.auth) as r:
        for line in r.iter_lines():
            lines.append(line)
            if line.startswith(": keep-alive"):
                break
    assert lines[0] == "retry: 2000" and "event: state" in lines
