"""Ingest of a run directory: whole metric lines only, truncation by a resume re-read without
duplicates, checkpoints by atomic rename, clips once finished and steady."""

import shutil

import numpy as np
from sqlalchemy import select

from backend import lifecycle
from backend.models import Checkpoint, Clip, Job, Metric
from mimic.render.video import Mp4Writer
from mimic.runs.rundir import RunDir
from worker.ingest import RunIngest


def new_job(db) -> int:
    with db.session() as s:
        return lifecycle.create_job(s, "synthetic", {}, max_attempts=3).id


def stored(db, job_id):
    with db.session() as s:
        return s.execute(
            select(Metric.name, Metric.step, Metric.value)
            .where(Metric.job_id == job_id)
            .order_by(Metric.name, Metric.step)
        ).all()


def test_metrics_are_tailed_by_whole_lines_and_survive_truncation(db, tmp_path):
    job_id = new_job(db)
    rd = RunDir(tmp_path / "run")
    rd.path.mkdir()
    ingest = RunIngest(db, job_id, rd.path)
    for k in range(1, 6):
        rd.log_metrics(k, {"loss": 1.0 / k, "reward": float(k)})
    with rd.metrics_file.open("a") as f:
        f.write('{"step": 6, "wall_time": 0.1, "lo')  # a line still being written
    ingest.metrics()
    assert [r.step for r in stored(db, job_id) if r.name == "loss"] == [1, 2, 3, 4, 5]
    with rd.metrics_file.open("a") as f:
        f.write('ss": 0.5}\n')
    ingest.metrics()
    assert [r.step for r in stored(db, job_id) if r.name == "loss"] == [1, 2, 3, 4, 5, 6]
    assert stored(db, job_id)[-1] == ("reward", 5, 5.0)  # step 6 logged no reward
    # a resume from the checkpoint of step 4 replaces the file and logs 5.. again
    rd.truncate_metrics_after(4)
    for k in range(5, 9):
        rd.log_metrics(k, {"loss": 1.0 / k, "reward": float(k)})
    ingest.metrics()
    loss = [r for r in stored(db, job_id) if r.name == "loss"]
    assert [r.step for r in loss] == list(range(1, 9))


def test_checkpoints_and_finished_clips_are_copied(db, tmp_path):
    job_id = new_job(db)
    rd = RunDir(tmp_path / "run")
    for step in (10, 20):
        path = rd.checkpoint_path(step)
        path.write_bytes(bytes([step]) * 100)
        rd.mark_latest(path)
    (rd.checkpoints / ".ckpt_00000030.pt.tmp").write_bytes(b"half")  # not yet renamed
    ingest = RunIngest(db, job_id, rd.path)
    ingest.checkpoints()
    with db.session() as s:
        ckpts = s.scalars(select(Checkpoint).order_by(Checkpoint.step)).all()
        assert [(c.step, c.data) for c in ckpts] == [(10, b"\n" * 100), (20, b"\x14" * 100)]
        assert s.get(Job, job_id).checkpoint_step == 20

    clip = rd.clips / "eval_00000020.mp4"
    with Mp4Writer(clip, 32, 32, fps=10) as video:
        for _ in range(5):
            video.write(np.zeros((32, 32, 3), dtype=np.uint8))
    shutil.copy(clip, rd.clips / "growing.mp4")
    (rd.clips / "growing.mp4").write_bytes(clip.read_bytes()[:300])  # still being encoded
    (rd.clips / "eval_00000020.png").write_bytes(b"png")
    ingest.clips()  # first look: not yet known to be steady
    with db.session() as s:
        assert s.scalars(select(Clip.name)).all() == []
    ingest.clips()
    with db.session() as s:
        (row,) = s.scalars(select(Clip)).all()
        assert row.name == "eval_00000020" and row.video == clip.read_bytes()
        assert row.poster == b"png"
    ingest.poll(final=True)  # the unfinished one is never taken
    with db.session() as s:
        assert s.scalars(select(Clip.name)).all() == ["eval_00000020"]
