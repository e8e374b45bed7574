"""Clip cadence and budget: which checkpoints of a training run get an evaluation clip.

The renders here are real child processes running a stand-in for `mimic eval` that writes the
video file it is given (rendering itself is tested in tests/mimic/test_render.py)."""

import sys
import time

import pytest

from worker.evalclips import ClipCadence, EvalClips

WRITE_VIDEO = (
    "import sys, pathlib; a = sys.argv; pathlib.Path(a[a.index('--video') + 1]).write_bytes(b'v')"
)


def test_cadence_keeps_the_last_clip_for_the_final_checkpoint():
    c = ClipCadence(min_interval_s=60, every=2, max_clips=3)
    assert not c.due(new_checkpoints=1, since_last_s=1e9, made=0, final=False)  # every 2nd
    assert not c.due(new_checkpoints=2, since_last_s=59, made=0, final=False)  # too soon
    assert c.due(new_checkpoints=2, since_last_s=60, made=0, final=False)
    assert not c.due(new_checkpoints=5, since_last_s=1e9, made=2, final=False)  # kept for final
    assert c.due(new_checkpoints=1, since_last_s=0, made=2, final=True)
    assert not c.due(new_checkpoints=1, since_last_s=0, made=3, final=True)  # budget spent


@pytest.fixture
def run_dir(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    return tmp_path


def checkpoint(run_dir, step: int, data: bytes | None = None) -> None:
    (run_dir / "checkpoints" / f"ckpt_{step:08d}.pt").write_bytes(data or f"w{step}".encode())


def settle(clips: EvalClips, final: bool = False) -> None:
    """Poll like the supervisor until no render runs and none is due."""
    deadline = time.monotonic() + 60
    while clips.poll(final) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert clips.proc is None or clips.proc.poll() is not None


def videos(run_dir) -> list[str]:
    return sorted(p.stem for p in (run_dir / "clips").glob("*.mp4"))


def clips_for(run_dir, cadence, stored=frozenset()) -> EvalClips:
    return EvalClips(run_dir, [sys.executable, "-c", WRITE_VIDEO], 1.0, 60.0, cadence, stored)


def test_every_kth_checkpoint_within_the_budget_then_the_final(run_dir):
    clips = clips_for(run_dir, ClipCadence(every=2, max_clips=3))
    checkpoint(run_dir, 1)
    settle(clips)
    assert videos(run_dir) == []  # one new checkpoint; two are asked for
    checkpoint(run_dir, 2)
    settle(clips)
    assert videos(run_dir) == ["eval_00000002"]
    for step in (3, 4, 5, 6):
        checkpoint(run_dir, step)
        settle(clips)
    assert videos(run_dir) == ["eval_00000002", "eval_00000004"]  # 6: the last is for the end
    checkpoint(run_dir, 7)
    settle(clips, final=True)
    assert videos(run_dir) == ["eval_00000002", "eval_00000004", "eval_00000007"]
    checkpoint(run_dir, 8)
    settle(clips, final=True)  # over budget
    assert len(videos(run_dir)) == 3


def test_interval_skips_and_an_unchanged_checkpoint_is_not_rendered(run_dir):
    clips = clips_for(run_dir, ClipCadence(min_interval_s=1e9, max_clips=10))
    checkpoint(run_dir, 1, b"same weights")
    settle(clips)
    checkpoint(run_dir, 2)
    settle(clips)
    assert videos(run_dir) == ["eval_00000001"]  # the interval has not passed
    (run_dir / "checkpoints" / "ckpt_00000002.pt").unlink()
    checkpoint(run_dir, 3, b"same weights")  # e.g. a resumed run saving what it loaded
    settle(clips, final=True)
    assert videos(run_dir) == ["eval_00000001"]


def test_the_budget_counts_clips_of_earlier_attempts(run_dir):
    stored = {"eval_00000001", "eval_00000002", "poster_of_something_else"}
    clips = clips_for(run_dir, ClipCadence(max_clips=3), stored)
    checkpoint(run_dir, 3)
    settle(clips)
    assert videos(run_dir) == []  # two made before this attempt; the third is the final's
    settle(clips, final=True)
    assert videos(run_dir) == ["eval_00000003"]
