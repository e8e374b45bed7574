"""The offline stages as service jobs on the embedded defaults, chained by `job:ID`: a train
run's checkpoints -> dataset -> dynamics -> MILO and BC; artefacts downloadable; bad
references refused at submit with 422 naming the field, and nothing queued."""

import signal

import pytest

from mimic.offline.dataset import OfflineDataset
from mimic.offline.dynamics import Ensemble
from tests.e2e.test_e2e_embedded import Served

ENV = {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk", "horizon": 1.0},
       "action_scaling": "none"}  # fmt: skip
TRAIN = {
    "env": ENV,
    "algo": {"name": "ppo", "minibatch_size": 64},
    "policy": {"hidden": [16], "value_hidden": [16]},
    "rollout": {"samples_per_iter": 64, "num_envs": 2},
    "iterations": 3,
    "checkpoint_every": 1,
    "eval_episodes": 0,
}
SMALL = {"hidden": [16], "value_hidden": [16]}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    server = Served(tmp_path_factory.mktemp("serve"))
    yield server
    server.http.close()
    server.proc.stop(60)
    assert server.proc.popen.returncode == 128 + signal.SIGTERM


def _succeeded(served, job_id: int, timeout: float = 300) -> dict:
    job = served.wait(job_id, {"succeeded", "failed"}, timeout=timeout)
    assert job["state"] == "succeeded", job["error"]
    return job


def _refused(served, kind: str, config: dict) -> list:
    before = len(served.http.get("/api/jobs").json())
    r = served.http.post("/api/jobs", json={"kind": kind, "config": config})
    assert r.status_code == 422, r.text
    assert len(served.http.get("/api/jobs").json()) == before  # nothing queued
    return r.json()["detail"][0]["loc"]


def _download(served, job_id: int, tmp_path) -> str:
    (ckpt,) = served.http.get(f"/api/jobs/{job_id}/checkpoints").json()[-1:]
    r = served.http.get(f"/api/checkpoints/{ckpt['id']}/download")
    assert r.status_code == 200
    path = tmp_path / f"{job_id}.pt"
    path.write_bytes(r.content)
    return str(path)


def test_stages_chain_by_job_id_and_refuse_bad_references(served, tmp_path):
    train = _succeeded(served, served.submit("train", TRAIN))["id"]

    # bad references: a missing job, a job of the wrong kind, an empty band
    assert _refused(served, "dataset", {"behaviour": "job:999999"})[-1] == "behaviour"
    loc = _refused(served, "dynamics", {"dataset": f"job:{train}"})
    assert loc == ["body", "config", "dataset"]
    loc = _refused(served, "dataset", {"behaviour": f"job:{train}", "iterations": [100, 200]})
    assert loc == ["body", "config", "iterations"]

    dataset = served.submit("dataset", {"behaviour": f"job:{train}", "iterations": [1, 2],
                                        "transitions": 80, "eval_episodes": 1,
                                        "horizon": 1.0})  # fmt: skip
    job = _succeeded(served, dataset)
    assert job["result"]["checkpoints_measured"] == 2  # iterations 1 and 2 of 0, 1, 2
    data = OfflineDataset.load(_download(served, dataset, tmp_path))
    assert data.num_transitions == job["result"]["transitions"] >= 80
    names = {m["name"] for m in served.http.get(f"/api/jobs/{dataset}/metric-names").json()}
    assert {"checkpoint_dtw_cost", "checkpoint_length"} <= names

    dynamics = served.submit("dynamics", {"dataset": f"job:{dataset}", "hidden": [32],
                                          "ensemble_size": 2, "epochs": 3,
                                          "replay_trajectories": 1, "replay_steps": 5})  # fmt: skip
    _succeeded(served, dynamics)
    ensemble, _ = Ensemble.load(_download(served, dynamics, tmp_path))
    assert len(ensemble) == 2
    names = {m["name"] for m in served.http.get(f"/api/jobs/{dynamics}/metric-names").json()}
    assert {"train_loss", "val_loss"} <= names

    # a stage whose input job has not succeeded is refused too
    assert _refused(served, "milo", {"dataset": f"job:{dataset}", "dynamics": f"job:{train}"})

    milo = served.submit("milo", {
        "dataset": f"job:{dataset}", "dynamics": f"job:{dynamics}", "expert": {"trajectories": 2},
        "discriminator": {"kind": "neural", "hidden": [16], "steps_per_iter": 2},
        "samples_per_iter": 64, "num_envs": 2, "iterations": 2, "eval_every": 1,
        "eval_episodes": 1, "policy": SMALL,
    })  # fmt: skip
    bc = served.submit("bc", {"dataset": f"job:{dataset}", "epochs": 2, "eval_every": 1,
                              "eval_episodes": 1, "policy": SMALL})  # fmt: skip
    _succeeded(served, milo)
    names = {m["name"] for m in served.http.get(f"/api/jobs/{milo}/metric-names").json()}
    assert {"ipm_return", "model_episode_length", "eval_dtw_cost", "eval_length"} <= names
    _succeeded(served, bc)
    names = {m["name"] for m in served.http.get(f"/api/jobs/{bc}/metric-names").json()}
    assert {"bc_nll", "eval_dtw_cost", "eval_length"} <= names
