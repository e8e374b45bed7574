"""mimic.jobs: validation with the kinds' schemas, run directories, `mimic job run`."""

import subprocess
import sys

import pytest
from pydantic import ValidationError

from mimic.jobs import job_kinds, validate_config
from mimic.runs.rundir import RunDir


def run_job(path):
    return subprocess.run(
        [sys.executable, "-m", "mimic.cli", "job", "run", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_render_job_runs_to_a_result(tmp_path):
    run = RunDir(tmp_path / "run")
    config = validate_config(
        "render", {"motion": "walk", "seconds": 0.5, "width": 64, "height": 48}
    )
    run.write_job("render", config.model_dump())
    done = run_job(run.path)
    assert done.returncode == 0, done.stdout + done.stderr
    result = run.read_result()
    assert result["frames"] == 15
    assert (run.path / "clips" / "walk.mp4").stat().st_size > 0
    assert (run.path / "clips" / "walk.png").exists()


@pytest.mark.parametrize(
    "config, field",
    [
        ({"motion": "nosuchclip"}, "motion"),
        ({"motion": "walk", "width": 63}, "width"),
        ({"motion": "walk", "seconds": -1}, "seconds"),
        ({"motion": "walk", "colour": 1}, "colour"),
    ],
)
def test_bad_render_configs_name_the_field(config, field):
    with pytest.raises(ValidationError) as info:
        validate_config("render", config)
    assert field in str(info.value)


def test_unknown_kind():
    with pytest.raises(KeyError, match="unknown job kind"):
        validate_config("teleport", {})


def test_rejected_job_exits_2_and_writes_no_result(tmp_path):
    run = RunDir(tmp_path / "run")
    run.write_job("render", {"motion": "walk", "fps": 0})
    done = run_job(run.path)
    assert done.returncode == 2
    assert "fps" in done.stdout
    assert run.read_result() is None


def test_a_clip_file_that_does_not_load_exits_2_naming_the_motion(tmp_path):
    clip = tmp_path / "broken.txt"
    clip.write_text('{"Loop": "wrap", "Frames": [[0.1, 1.0]]}')  # a frame of 2 numbers, not 44
    run = RunDir(tmp_path / "run")
    run.write_job("render", validate_config("render", {"motion": str(clip)}).model_dump())
    done = run_job(run.path)
    assert done.returncode == 2 and run.read_result() is None
    assert "job config error in motion:" in done.stdout and "broken.txt" in done.stdout


def test_every_kind_publishes_a_json_schema():
    for kind in job_kinds().values():
        schema = kind.config_model.model_json_schema()
        assert schema["type"] == "object" and schema["properties"]


def test_metrics_log_round_trip_and_truncation(tmp_path):
    run = RunDir(tmp_path)
    for step in range(5):
        run.log_metrics(step, {"return": step * 1.5, "bad": float("nan")})
    rows = run.read_metrics()
    assert [r["step"] for r in rows] == list(range(5))
    assert rows[2]["return"] == 3.0 and "bad" not in rows[2]
    with run.metrics_file.open("a") as f:
        f.write('{"step": 5, "retu')  # a row cut short by a kill
    assert len(run.read_metrics()) == 5
    run.truncate_metrics_after(2)
    assert [r["step"] for r in run.read_metrics()] == [0, 1, 2]


def test_latest_checkpoint_marker(tmp_path):
    run = RunDir(tmp_path)
    assert run.latest_checkpoint() is None
    path = run.checkpoint_path(7)
    path.write_bytes(b"x")
    run.mark_latest(path)
    assert run.latest_checkpoint() == path
