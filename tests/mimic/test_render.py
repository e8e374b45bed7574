"""Offscreen rendering of a clip to H.264 MP4, through the API and the CLI."""

import json
import subprocess
import sys

import imageio.v2 as imageio
import imageio_ffmpeg
import numpy as np
import pytest

from mimic.motion import load_motion, motion_path
from mimic.render import RenderSettings, render_motion


def decode(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    return meta, frames


def atom_offsets(path):
    """Top-level MP4 box types in file order."""
    data = path.read_bytes()
    boxes, i = [], 0
    while i + 8 <= len(data):
        size = int.from_bytes(data[i : i + 4], "big")
        boxes.append(data[i + 4 : i + 8].decode("latin-1"))
        if size < 8:
            break
        i += size
    return boxes


def test_rendered_mp4_decodes_to_the_expected_frames(tmp_path):
    out = tmp_path / "walk.mp4"
    poster = tmp_path / "walk.png"
    result = render_motion(
        load_motion(motion_path("walk")),
        out,
        seconds=1.5,
        settings=RenderSettings(width=96, height=64),
        poster=poster,
    )
    assert result["frames"] == 45
    meta, frames = decode(out)
    assert len(frames) == 45
    assert meta["codec"] == "h264"
    assert meta["pix_fmt"].startswith("yuv420p")
    assert meta["size"] == (96, 64)
    boxes = atom_offsets(out)
    assert boxes.index("moov") < boxes.index("mdat")  # faststart: playable while downloading
    # the character moves: frames differ, and they are not blank
    assert np.abs(frames[0].astype(int) - frames[20].astype(int)).mean() > 0.5
    assert frames[10].std() > 5
    assert imageio.imread(poster).shape == (64, 96, 3)


def test_odd_or_tiny_sizes_are_refused():
    with pytest.raises(ValueError, match="even number"):
        RenderSettings(width=101, height=64)
    with pytest.raises(ValueError, match="height"):
        RenderSettings(width=64, height=8)


def mimic(*args):
    return subprocess.run(
        [sys.executable, "-m", "mimic.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_render_writes_the_mp4_and_says_where(tmp_path):
    out = tmp_path / "clip.mp4"
    done = mimic(
        "motion", "render", "spinkick", "-o", str(out), "--seconds", "1", "--size", "64x64"
    )
    assert done.returncode == 0, done.stderr
    assert str(out) in done.stdout
    assert len(decode(out)[1]) == 30


def test_cli_render_rejects_bad_arguments_and_writes_nothing(tmp_path):
    out = tmp_path / "clip.mp4"
    done = mimic("motion", "render", "walk", "-o", str(out), "--size", "63x64")
    assert done.returncode == 2
    assert "even number" in done.stderr
    done = mimic("motion", "render", "nosuchclip", "-o", str(out))
    assert done.returncode == 2 and "nosuchclip" in done.stderr
    assert not out.exists()


def test_cli_inspect_json():
    done = mimic("motion", "inspect", "kick", "--json")
    assert done.returncode == 0, done.stderr
    facts = json.loads(done.stdout)
    assert facts["frames"] == 47
    assert facts["loop"] == "none"
    assert facts["duration_s"] == pytest.approx(1.5333, abs=1e-4)
    assert facts["cycle_offset_m"] is None


def test_cli_inspect_bad_file(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text('{"Loop": "wrap"}')
    done = mimic("motion", "inspect", str(bad))
    assert done.returncode == 2
    assert str(bad) in done.stderr and "missing key 'Frames'" in done.stderr
