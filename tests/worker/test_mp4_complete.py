"""A clip is taken only once ffmpeg has finished it: boxes tile the file and moov exists."""

import numpy as np

from mimic.render.video import Mp4Writer
from worker.mp4 import is_complete_mp4


def test_finished_video_is_complete_and_cut_copies_are_not(tmp_path):
    path = tmp_path / "v.mp4"
    rng = np.random.default_rng(0)
    with Mp4Writer(path, 32, 32, fps=10) as video:
        for _ in range(10):
            video.write(rng.integers(0, 255, (32, 32, 3), dtype=np.uint8))
    assert is_complete_mp4(path)
    data = path.read_bytes()
    for cut in (len(data) - 1, len(data) // 2, 7):
        partial = tmp_path / f"cut{cut}.mp4"
        partial.write_bytes(data[:cut])
        assert not is_complete_mp4(partial)
    open_ended = tmp_path / "open.mp4"  # an mdat of size 0 ("to the end") while writing
    open_ended.write_bytes(b"\x00\x00\x00\x00mdat" + b"x" * 100)
    assert not is_complete_mp4(open_ended)
    assert not is_complete_mp4(tmp_path / "missing.mp4")
