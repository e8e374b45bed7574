"""Checkpoint retention: the newest N, every Kth to arrive, the best by the run's evaluation
and any a waiting job names are kept as checkpoints are ingested; the rest leave the database
and are not copied in again by a later attempt. Progress is carried as the run wrote it."""

import json

from sqlalchemy import select

from backend import lifecycle
from backend.models import Checkpoint, Job
from backend.retention import Retention, Row, eval_value
from mimic.runs.rundir import RunDir
from worker.ingest import RunIngest, read_progress


def rows(n: int, scores: dict[int, float]) -> list[Row]:
    return [Row(f"c{k}", k, 10 * k, scores.get(k)) for k in range(1, n + 1)]


def test_policy_keeps_last_every_kth_and_best():
    r = Retention(keep_last=3, keep_every=10, keep_best=True, best_mode="max")
    scored = rows(25, {5: 1.0, 7: 9.0, 12: float("nan"), 24: 3.0})
    assert r.kept(scored) == {"c23", "c24", "c25", "c10", "c20", "c7"}
    low = Retention(keep_last=1, keep_every=0, keep_best=True, best_mode="min")
    assert low.kept(scored) == {"c25", "c5"}
    assert Retention(keep_last=2, keep_every=0, keep_best=False).kept(scored) == {"c24", "c25"}
    assert Retention(keep_last=1, keep_every=0).kept(rows(3, {1: 2.0, 2: 2.0})) == {"c3", "c2"}


def test_eval_value_reads_a_dotted_key_and_refuses_non_numbers():
    record = {"return": {"mean": 4.5, "bad": "x", "flag": True}, "length": 3}
    assert eval_value(record, "return.mean") == 4.5
    assert eval_value(record, "length") == 3.0
    for key in ("return.bad", "return.flag", "return.none", "return.mean.deeper", "nope"):
        assert eval_value(record, key) is None, key


def stored(db, job_id) -> list[tuple[int, int, float | None]]:
    with db.session() as s:
        return s.execute(
            select(Checkpoint.step, Checkpoint.seq, Checkpoint.eval_value)
            .where(Checkpoint.job_id == job_id)
            .order_by(Checkpoint.step)
        ).all()


def write_checkpoint(rd: RunDir, step: int, score: float | None, name: str | None = None):
    if score is not None:
        rd.evals.mkdir(parents=True, exist_ok=True)
        record = {"return": {"mean": score}, "iteration": step}
        (rd.evals / f"{name or f'iter_{step:08d}'}.json").write_text(json.dumps(record))
    path = rd.checkpoint_path(step)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"w%d" % step)


def test_ingest_applies_the_policy_as_checkpoints_arrive(db, tmp_path):
    with db.session() as s:
        job_id = lifecycle.create_job(s, "train", {}, max_attempts=3).id
    rd = RunDir(tmp_path / "run")
    policy = Retention(keep_last=2, keep_every=3, keep_best=True, best_mode="max")
    ingest = RunIngest(db, job_id, rd.path, policy, "return.mean")
    scores = {1: 1.0, 2: 8.0, 3: 2.0, 4: 3.0, 5: 4.0, 6: 1.0, 7: 0.5}
    for step, score in scores.items():
        write_checkpoint(rd, step, score)
        ingest.checkpoints()
    # last two (6, 7), every third to arrive (3, 6), the best (2: 8.0)
    assert stored(db, job_id) == [(2, 2, 8.0), (3, 3, 2.0), (6, 6, 1.0), (7, 7, 0.5)]

    # a checkpoint a queued job names (as resolved at submit) is kept while that job waits
    with db.session() as s:
        pinned = s.scalar(select(Checkpoint.id).where(Checkpoint.step == 7))
        path = tmp_path / "home" / "artifacts" / "checkpoints" / f"{pinned}.pt"
        waiting = lifecycle.create_job(s, "evaluate", {"source": str(path)}, max_attempts=1)
    # the last checkpoint's evaluation is written after it (eval/final.json) and then counts
    write_checkpoint(rd, 8, None)
    ingest.checkpoints()
    assert [r[0] for r in stored(db, job_id)] == [2, 3, 6, 7, 8]
    write_checkpoint(rd, 9, None)
    ingest.checkpoints()
    assert [r[0] for r in stored(db, job_id)] == [2, 3, 6, 7, 8, 9]
    (rd.evals / "final.json").write_text(json.dumps({"return": {"mean": 9.5}, "iteration": 9}))
    ingest.checkpoints()  # 9 is now the best: 2 goes
    expected = [(3, 3, 2.0), (6, 6, 1.0), (7, 7, 0.5), (8, 8, None), (9, 9, 9.5)]
    assert stored(db, job_id) == expected
    with db.session() as s:
        lifecycle.request_cancel(s, s.get(Job, waiting.id))
    write_checkpoint(rd, 10, None)
    ingest.checkpoints()
    assert [r[0] for r in stored(db, job_id)] == [3, 6, 9, 10]

    # the next attempt's ingest does not copy the pruned files (still on disk) back in
    assert (rd.checkpoints / "ckpt_00000001.pt").exists()
    again = RunIngest(db, job_id, rd.path, policy, "return.mean")
    again.checkpoints()
    assert [r[0] for r in stored(db, job_id)] == [3, 6, 9, 10]
    write_checkpoint(rd, 11, 0.0)
    again.checkpoints()
    assert stored(db, job_id)[-1] == (11, 11, 0.0)  # seq keeps counting


def test_progress_is_carried_with_its_unit_and_junk_is_dropped(tmp_path):
    path = tmp_path / "progress.json"
    path.write_text(json.dumps({"done": 90.5, "total": 240, "unit": "s"}))
    assert read_progress(tmp_path) == {"done": 90.5, "total": 240.0, "unit": "s"}
    for junk in ('{"done": "9", "total": 10}', '{"done": true, "total": 10}', "[1, 2]",
                 '{"done": 1e999, "total": 10}', '{"done": 1}', "{not json"):  # fmt: skip
        path.write_text(junk)
        assert read_progress(tmp_path) is None, junk
