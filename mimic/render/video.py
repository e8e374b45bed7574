"""H.264 MP4 (yuv420p, faststart) through the ffmpeg that imageio-ffmpeg bundles."""

import os
from pathlib import Path

import imageio_ffmpeg
import numpy as np


class Mp4Writer:
    """Write RGB frames of one size to an MP4 that browsers play and can seek progressively."""

    def __init__(self, path: str | os.PathLike, width: int, height: int, fps: float = 30.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.size = (width, height)
        self.frames = 0
        self._gen = imageio_ffmpeg.write_frames(
            str(self.path),
            self.size,
            fps=fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            macro_block_size=2,
            output_params=["-movflags", "+faststart", "-preset", "veryfast", "-crf", "23"],
        )
        self._gen.send(None)

    def write(self, frame: np.ndarray) -> None:
        h, w = frame.shape[:2]
        if (w, h) != self.size:
            raise ValueError(f"frame is {w}x{h}, the video is {self.size[0]}x{self.size[1]}")
        self._gen.send(np.ascontiguousarray(frame, dtype=np.uint8))
        self.frames += 1

    def close(self) -> None:
        self._gen.close()

    def __enter__(self) -> "Mp4Writer":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close()
        if exc_type is not None:  # never leave a truncated video behind
            self.path.unlink(missing_ok=True)
