"""Clips are served with HTTP Range from the database; checkpoints download by opaque id."""

import hashlib
import os

from backend import lifecycle
from backend.models import Checkpoint, Clip


def job_with_artifacts(svc) -> tuple[int, str, bytes, str, bytes]:
    video, ckpt = os.urandom(5000), os.urandom(3000)
    with svc.db.session() as s:
        job = lifecycle.create_job(s, "render", {}, max_attempts=1)
        clip = Clip(
            job_id=job.id,
            name="walk",
            video=video,
            poster=b"\x89PNG fake",
            size=len(video),
            sha256=hashlib.sha256(video).hexdigest(),
        )
        cp = Checkpoint(
            job_id=job.id,
            step=40,
            seq=1,
            filename="ckpt_00000040.pt",
            data=ckpt,
            size=len(ckpt),
            sha256=hashlib.sha256(ckpt).hexdigest(),
        )
        s.add_all([clip, cp])
        s.flush()
        return job.id, clip.id, video, cp.id, ckpt


def test_clip_ranges(service):
    job_id, clip_id, video, _, _ = job_with_artifacts(service)
    (listed,) = service.get(f"/api/jobs/{job_id}/clips").json()
    assert listed["id"] == clip_id and listed["size"] == 5000
    url = listed["video_url"]
    full = service.get(url)
    assert full.status_code == 200 and full.content == video
    assert full.headers["accept-ranges"] == "bytes"
    part = service.get(url, headers={"Range": "bytes=100-199"})
    assert part.status_code == 206 and part.content == video[100:200]
    assert part.headers["content-range"] == "bytes 100-199/5000"
    tail = service.get(url, headers={"Range": "bytes=-10"})
    assert tail.status_code == 206 and tail.content == video[-10:]
    rest = service.get(url, headers={"Range": "bytes=4990-"})
    assert rest.content == video[4990:] and rest.headers["content-range"] == "bytes 4990-4999/5000"
    clipped = service.get(url, headers={"Range": "bytes=4000-99999"})
    assert clipped.content == video[4000:]
    bad = service.get(url, headers={"Range": "bytes=6000-7000"})
    assert bad.status_code == 416 and bad.headers["content-range"] == "bytes */5000"
    assert service.get(listed["poster_url"]).content == b"\x89PNG fake"
    assert service.get(f"/api/clips/{'0' * 32}/video").status_code == 404
    assert service.get("/api/clips/../video").status_code in (404, 422)
    assert service.get("/api/clips/NOTHEX/video").status_code == 422


def test_checkpoint_download(service):
    job_id, _, _, ckpt_id, data = job_with_artifacts(service)
    (listed,) = service.get(f"/api/jobs/{job_id}/checkpoints").json()
    assert listed["step"] == 40 and listed["sha256"] == hashlib.sha256(data).hexdigest()
    r = service.get(listed["download_url"])
    assert r.status_code == 200 and r.content == data
    assert "ckpt_00000040.pt" in r.headers["content-disposition"]
    assert service.get(f"/api/checkpoints/{'f' * 32}/download").status_code == 404
