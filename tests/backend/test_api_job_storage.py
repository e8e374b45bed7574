"""Job detail shows what the job's artifacts take in the database; list and detail carry the
run's progress in the unit of its binding limit, with the fraction done."""

import hashlib

from backend import lifecycle
from backend.models import Checkpoint, Clip


def add_artifacts(svc, job_id: int) -> None:
    with svc.db.session() as s:
        for seq, size in enumerate((1000, 2500), start=1):
            data = bytes(size)
            s.add(
                Checkpoint(
                    job_id=job_id,
                    step=10 * seq,
                    seq=seq,
                    filename=f"ckpt_{10 * seq:08d}.pt",
                    size=size,
                    sha256=hashlib.sha256(data).hexdigest(),
                    data=data,
                )
            )
        video = bytes(700)
        s.add(Clip(job_id=job_id, name="eval_00000020", video=video, poster=bytes(33),
                   size=len(video), sha256=hashlib.sha256(video).hexdigest()))  # fmt: skip


def test_detail_counts_checkpoint_and_clip_bytes(service):
    with service.db.session() as s:
        job_id = lifecycle.create_job(s, "train", {}, max_attempts=1).id
        other = lifecycle.create_job(s, "train", {}, max_attempts=1).id
    assert service.get(f"/api/jobs/{job_id}").json()["storage"] == {
        "checkpoints": 0,
        "checkpoint_bytes": 0,
        "clips": 0,
        "clip_bytes": 0,
        "total_bytes": 0,
    }
    add_artifacts(service, job_id)
    add_artifacts(service, other)  # another job's artifacts are not counted
    assert service.get(f"/api/jobs/{job_id}").json()["storage"] == {
        "checkpoints": 2,
        "checkpoint_bytes": 3500,
        "clips": 1,
        "clip_bytes": 733,
        "total_bytes": 4233,
    }


def test_progress_in_the_runs_unit_in_list_and_detail(service):
    with service.db.session() as s:
        job_id = lifecycle.create_job(s, "train", {}, max_attempts=1).id
        assert lifecycle.claim(s, job_id, "w1") is not None
    progress = service.get(f"/api/jobs/{job_id}").json()["progress"]
    assert progress == {"done": None, "total": None, "unit": None, "fraction": None}
    with service.db.session() as s:  # a 4-minute run bound by max_wall_time_s
        lifecycle.heartbeat(s, job_id, "w1", {"done": 60.0, "total": 240.0, "unit": "s"})
    expected = {"done": 60.0, "total": 240.0, "unit": "s", "fraction": 0.25}
    assert service.get(f"/api/jobs/{job_id}").json()["progress"] == expected
    (listed,) = [j for j in service.get("/api/jobs").json()["items"] if j["id"] == job_id]
    assert listed["progress"] == expected
    with service.db.session() as s:  # a run past its estimate still shows at most 100 %
        lifecycle.heartbeat(s, job_id, "w1", {"done": 5e6, "total": 4e6, "unit": "samples"})
    assert service.get(f"/api/jobs/{job_id}").json()["progress"]["fraction"] == 1.0
