"""A real `train` job that checkpoints every iteration, supervised by the worker: it gets a
bounded number of evaluation clips (the final checkpoint's among them, each a real MuJoCo
render) and the database keeps only the checkpoints the retention policy names."""

import json
from pathlib import Path

import yaml
from sqlalchemy import select

from backend import lifecycle
from backend.db import Database
from backend.models import Checkpoint, Clip, Job
from backend.queue import JobQueue
from backend.settings import Settings
from mimic.jobs import job_kinds
from worker.supervisor import Supervisor

REPO = Path(__file__).resolve().parents[2]


def test_checkpoint_every_iteration_gets_few_clips_and_few_stored_checkpoints(tmp_path):
    settings = Settings(
        home=tmp_path / "home",
        poll_interval_s=0.05,
        eval_clip_min_interval_s=0,
        eval_clip_every=1,
        eval_clip_max=3,
        eval_clip_seconds=0.5,
        checkpoint_keep_last=2,
        checkpoint_keep_every=4,
        checkpoint_keep_best=True,
    )
    db = Database(settings.db_url)
    db.migrate()
    config = yaml.safe_load((REPO / "configs" / "smoke_ppo.yaml").read_text())
    config.update(iterations=10, checkpoint_every=1, eval_every=1, eval_episodes=1)
    config = job_kinds()["train"].config_model.model_validate(config).model_dump(mode="json")
    with db.session() as s:
        job_id = lifecycle.create_job(s, "train", config, max_attempts=1).id

    state = Supervisor(settings, db, JobQueue(settings), "w-test").run(job_id)

    assert state == "succeeded"
    with db.session() as s:
        run_dir = settings.run_dir(s.get(Job, job_id))
    on_disk = sorted(p.name for p in (run_dir / "checkpoints").glob("ckpt_*.pt"))
    evals = {}  # step -> the run's evaluation, from its own records
    for path in (run_dir / "eval").glob("*.json"):
        record = json.loads(path.read_text())
        evals[record["iteration"]] = record["return"]["mean"]
    with db.session() as s:
        final = s.get(Job, job_id).checkpoint_step
        ckpts = s.execute(
            select(Checkpoint.seq, Checkpoint.step, Checkpoint.eval_value).order_by(Checkpoint.seq)
        ).all()
        clips = s.scalars(select(Clip.name)).all()
    n = len(on_disk)
    assert n >= 9  # the run kept all of its own files
    assert [c.seq for c in ckpts][-2:] == [n - 1, n]  # the newest two
    assert {4, 8} <= {c.seq for c in ckpts}  # every fourth
    assert all(c.eval_value == evals[c.step] for c in ckpts)
    best = max(evals, key=lambda step: (evals[step], step))
    assert best in {c.step for c in ckpts}
    assert len(ckpts) <= 5
    # at most three clips for ten checkpoints, the final one's always
    assert 1 <= len(clips) <= 3 and f"eval_{final:08d}" in clips
    db.dispose()
