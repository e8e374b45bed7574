"""References are read where the engine types them (mimic/references.py): an offline stage's
`job:ID` inputs are checked for the kind (and state) of the job, a behaviour job's checkpoints
are chosen by the `iterations` band its marker names, and a string of a reference's shape in
any other field is left to the config model."""

from pathlib import Path

from sqlalchemy import func, select

from backend import lifecycle
from backend.models import Checkpoint, Job


def jobs(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(Job.id)))


def job_with_checkpoints(svc, kind: str, steps: list[int], state: str | None = None) -> int:
    with svc.db.session() as s:
        job = lifecycle.create_job(s, kind, {}, max_attempts=1)
        if state is not None:
            job.state = state
        for seq, step in enumerate(steps, 1):
            s.add(Checkpoint(job_id=job.id, step=step, seq=seq, filename=f"ckpt_{step}.pt",
                             size=1, sha256="0" * 64, data=bytes([step])))  # fmt: skip
        s.flush()
        return job.id


def refused(svc, kind: str, config: dict) -> dict:
    r = svc.post("/api/jobs", {"kind": kind, "config": config})
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    return err


def test_a_behaviour_job_becomes_its_checkpoints_inside_the_iterations_band(service):
    train = job_with_checkpoints(service, "train", [0, 1, 2])
    r = service.post(
        "/api/jobs",
        {"kind": "dataset", "config": {"behaviour": f"job:{train}", "iterations": [1, 2]}},
    )
    assert r.status_code == 201, r.text
    paths = r.json()["config"]["behaviour"]
    assert [Path(p).read_bytes() for p in paths] == [b"\x01", b"\x02"]
    assert all("/artifacts/checkpoints/" in p for p in paths)
    # no band: all of them
    r = service.post("/api/jobs", {"kind": "dataset", "config": {"behaviour": f"job:{train}"}})
    assert r.status_code == 201 and len(r.json()["config"]["behaviour"]) == 3
    empty = job_with_checkpoints(service, "train", [])
    before = jobs(service)
    err = refused(service, "dataset", {"behaviour": f"job:{train}", "iterations": [100, 200]})
    assert err["loc"] == ["body", "config", "iterations"]
    assert (
        err["msg"] == f"no checkpoint of job {train} in the band (100.0, 200.0); its steps: 0, 1, 2"
    )
    err = refused(service, "dataset", {"behaviour": f"job:{empty}"})
    assert err["loc"] == ["body", "config", "behaviour"]
    assert err["msg"] == f"no checkpoint of job {empty} in the band None; its steps: none"
    err = refused(service, "dataset", {"behaviour": "job:999999"})
    assert err["loc"] == ["body", "config", "behaviour"] and err["msg"] == "no job 999999"
    assert jobs(service) == before


def test_a_stage_input_must_be_a_succeeded_job_of_the_kind_it_needs(service):
    train = job_with_checkpoints(service, "train", [0], state="succeeded")
    queued = job_with_checkpoints(service, "dataset", [3])
    done = job_with_checkpoints(service, "dataset", [4], state="succeeded")
    before = jobs(service)
    err = refused(service, "dynamics", {"dataset": f"job:{train}"})
    assert err["loc"] == ["body", "config", "dataset"]
    assert err["msg"] == f"job {train} is a 'train' job; dataset needs a 'dataset' job"
    err = refused(service, "bc", {"dataset": f"job:{queued}"})
    assert err["loc"] == ["body", "config", "dataset"]
    assert err["msg"] == f"job {queued} is queued; its output exists once it succeeded"
    err = refused(service, "milo", {"dataset": f"job:{done}", "dynamics": f"job:{done}"})
    assert err["loc"] == ["body", "config", "dynamics"]
    assert err["msg"] == f"job {done} is a 'dataset' job; dynamics needs a 'dynamics' job"
    assert jobs(service) == before
    r = service.post("/api/jobs", {"kind": "dynamics", "config": {"dataset": f"job:{done}"}})
    assert r.status_code == 201, r.text
    assert Path(r.json()["config"]["dataset"]).read_bytes() == b"\x04"


def test_a_reference_s_shape_outside_a_reference_field_is_the_model_s_to_judge(service):
    """`name` is a record name, not a reference: its pattern refuses the colon (before, the
    API read "job:1" there as a job's checkpoint)."""
    err = refused(service, "evaluate", {"source": "policy:walk", "name": "job:1"})
    assert err["loc"] == ["body", "config", "name"] and err["type"] == "string_pattern_mismatch"
    err = refused(service, "train", {"env": {"id": "upload:walk"}})
    assert err["loc"] == ["body", "config", "env", "id"] and "not allowed" in err["msg"]
    assert jobs(service) == 0


def test_server_paths_are_refused_in_a_list_of_references_too(service):
    if service.settings.server_paths_allowed:
        return  # embedded: paths are the researcher's own
    err = refused(service, "dataset", {"behaviour": ["policy:walk", "/etc/passwd"]})
    assert err["loc"] == ["body", "config", "behaviour", 1]
    assert "server file path" in err["msg"]
    err = refused(service, "train", {"algo": {"name": "bc", "expert": {
        "source": "dataset", "path": "~/demos.npz"}}})  # fmt: skip
    assert err["loc"] == ["body", "config", "algo", "expert", "path"]
    assert "server file path" in err["msg"]
