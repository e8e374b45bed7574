"""Typed configs at submit: env options, ids, sizes and memory are 422 naming the field; shipped
policies are listed and named as policy:NAME; in production mode no config names a file of
the server, a bare name included."""

import json

import pytest
from sqlalchemy import func, select

from backend import references
from backend.models import Job

TRAIN = {"env": {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk"}}}


def count_jobs(svc) -> int:
    with svc.db.session() as s:
        return s.scalar(select(func.count(Job.id)))


def submit(svc, kind: str, config: dict):
    return svc.post("/api/jobs", {"kind": kind, "config": config})


def test_the_train_schema_publishes_each_envs_options(service):
    kinds = {k["name"]: k["config_schema"] for k in service.get("/api/kinds").json()}
    defs = kinds["train"]["$defs"]
    assert {"ImitateOptions", "AMPOptions", "HeadingAMPOptions", "GymOptions"} <= set(defs)
    assert {
        "motion",
        "horizon",
        "control_hz",
        "reset_options",
        "fall_bodies",
        "reward_weights",
    } <= set(defs["ImitateOptions"]["properties"])
    assert defs["PolicyConfig"]["properties"]["hidden"]["maxItems"] == 8


@pytest.mark.parametrize(
    "config, loc, words",
    [
        (
            {"env": {**TRAIN["env"], "kwargs": {"motion": "no_such_clip"}}},
            ["env", "kwargs", "motion"],
            "no motion",
        ),
        (
            {"env": {**TRAIN["env"], "kwargs": {"horizon": -1}}},
            ["env", "kwargs", "horizon"],
            "greater than",
        ),
        ({"env": {"id": "NoSuchEnv-v9"}}, ["env", "id"], "not allowed"),
        ({"env": {"id": "os:system"}}, ["env", "id"], "not allowed"),
        ({"policy": {"hidden": [1_000_000_000]}}, ["policy", "hidden", 0], "less than"),
        ({"policy": {"hidden": [16384] * 8}}, ["policy", "hidden"], "GiB"),
        ({"rollout": {"num_envs": 1_000_000}}, ["rollout", "num_envs"], "less than"),
        ({"iterations": 10**30}, ["iterations"], "less than"),
        ({"algo": {"name": "amp"}}, ["env", "id"], "AMP"),
    ],
)
def test_a_bad_train_config_is_422_naming_the_field_and_stores_nothing(
    sqlite_service, config, loc, words
):
    r = submit(sqlite_service, "train", config)
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "config", *loc] and words in err["msg"]
    assert count_jobs(sqlite_service) == 0


def test_synthetic_sizes_are_bounded(sqlite_service):
    r = submit(sqlite_service, "synthetic", {"rows": 1_000_000, "dim": 4096})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "config", "rows"]
    r = submit(sqlite_service, "synthetic", {"batch": 10**12})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "config", "batch"]


@pytest.fixture
def policies(tmp_path, monkeypatch):
    folder = tmp_path / "policies"
    folder.mkdir()
    (folder / "walk.pt").write_bytes(b"weights")  # the API never opens it
    sidecar = {"format": "mimiclab-policy", "env": {"id": "mimic/HumanoidImitate-v0"}, "seed": 0}
    (folder / "walk.json").write_text(json.dumps(sidecar))
    (folder / "bare.pt").write_bytes(b"weights")
    (folder / "broken.pt").write_bytes(b"weights")
    (folder / "broken.json").write_text("{not json")
    monkeypatch.setattr(references, "POLICIES_DIR", folder)
    return folder


def test_shipped_policies_are_listed_and_named_by_reference(service, policies):
    listed = {p["name"]: p for p in service.get("/api/policies").json()}
    assert set(listed) == {"walk", "bare", "broken"}
    walk = listed["walk"]
    assert walk["reference"] == "policy:walk" and walk["env_id"] == "mimic/HumanoidImitate-v0"
    assert walk["metadata"]["seed"] == 0 and walk["size_bytes"] == 7 and walk["problem"] is None
    assert listed["bare"]["metadata"] is None and "no bare.json" in listed["bare"]["problem"]
    assert listed["broken"]["problem"].startswith("broken.json:")
    r = submit(service, "evaluate", {"source": "policy:walk", "episodes": 1})
    assert r.status_code == 201, r.text
    job = r.json()
    assert job["config"]["source"] == str((policies / "walk.pt").resolve())
    # a clone re-validates the resolved path: a shipped policy is not a forbidden server path
    clone = service.post(f"/api/jobs/{job['id']}/clone", {})
    assert clone.status_code == 201, clone.text
    play = submit(service, "play", {"source": "policy:walk", "seconds": 2})
    assert play.status_code == 201 and play.json()["config"]["source"] == job["config"]["source"]
    r = submit(service, "evaluate", {"source": "policy:nosuch"})
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "config", "source"]
    assert err["msg"] == "no shipped policy 'nosuch'; shipped: bare, broken, walk"
    assert count_jobs(service) == 3


def test_a_train_job_warm_starts_from_a_shipped_policy(service, policies):
    config = {**TRAIN, "warm_start": {"policy": "policy:walk", "critic_iterations": 5}}
    r = submit(service, "train", config)
    assert r.status_code == 201, r.text
    assert r.json()["config"]["warm_start"]["policy"] == str((policies / "walk.pt").resolve())
    r = submit(service, "train", {**TRAIN, "warm_start": {"policy": "policy:nosuch"}})
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "config", "warm_start", "policy"]
    assert err["msg"].startswith("no shipped policy 'nosuch'")
    r = submit(service, "train", {**TRAIN, "algo": {"name": "trpo"},
                                  "warm_start": {"policy": "policy:walk"}})  # fmt: skip
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == [
        "body", "config", "warm_start"
    ]  # fmt: skip
    assert count_jobs(service) == 1


def test_production_mode_refuses_bare_names_of_files_and_unusable_paths(
    service, tmp_path, monkeypatch
):
    """A bare name would be opened in the worker's working directory; a path too long to
    look up is refused too (it was a 500). Embedded, paths are the researcher's own."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "secret.txt").write_text("not a clip")
    (tmp_path / "secret").write_text("not a clip")
    production = not service.settings.server_paths_allowed
    values = (
        ("secret.txt", "secret", "elsewhere.txt", "a/" * 2500) if production else ("a/" * 2500,)
    )
    for value in values:
        r = submit(service, "render", {"motion": value})
        assert r.status_code == 422, (value[:20], r.text)
        (err,) = r.json()["detail"]
        assert err["loc"] == ["body", "config", "motion"]
        assert ("server file path" if production else "no motion") in err["msg"]
    assert count_jobs(service) == 0
    assert submit(service, "render", {"motion": "walk", "seconds": 1}).status_code == 201


def test_the_repository_s_shipped_controllers_are_listed(sqlite_service):
    listed = {p["name"]: p for p in sqlite_service.get("/api/policies").json()}
    assert {"walk", "spinkick", "amp_walk"} <= set(listed)
    for name in ("walk", "spinkick", "amp_walk"):
        assert listed[name]["problem"] is None and listed[name]["reference"] == f"policy:{name}"
        assert listed[name]["metadata"]["evaluation"]["episodes"] == 16
