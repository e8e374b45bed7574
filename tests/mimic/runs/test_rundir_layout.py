"""The run directory's layout as readers see it: looking creates nothing, checkpoints are
listed by their step, and a writer's file gets its folder."""

from mimic.runs.rundir import RunDir, checkpoint_step


def test_reading_the_layout_of_an_empty_run_creates_nothing(tmp_path):
    rd = RunDir(tmp_path / "run")
    paths = [rd.checkpoints, rd.clips, rd.evals, rd.eval_file("final"), rd.clip_file("x")]
    paths += [rd.metrics_file, rd.progress_file, rd.result_file, rd.log_file]
    assert all(p.is_relative_to(rd.path) for p in paths)
    assert rd.checkpoint_files() == [] and rd.latest_checkpoint() is None
    assert rd.read_result() is None and rd.read_metrics() == []
    assert not rd.path.exists()


def test_checkpoints_are_listed_by_step_and_other_files_ignored(tmp_path):
    rd = RunDir(tmp_path)
    for step in (100, 7, 25):
        rd.checkpoint_path(step).write_bytes(b"x")
    (rd.checkpoints / "ckpt_3.pt.tmp").write_bytes(b"half")
    (rd.checkpoints / "notes.txt").write_text("")
    rd.mark_latest(rd.checkpoint_path(100))
    assert [s for s, _ in rd.checkpoint_files()] == [7, 25, 100]
    assert rd.latest_checkpoint() == rd.checkpoint_path(100)
    assert checkpoint_step("ckpt_00000042.pt") == 42 and checkpoint_step("latest") is None


def test_a_writer_gets_the_folder_of_its_file(tmp_path):
    rd = RunDir(tmp_path)
    clip = rd.writable(rd.clip_file("eval_00000001"))
    assert clip.parent.is_dir() and clip.name == "eval_00000001.mp4" and not clip.exists()
