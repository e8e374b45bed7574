"""Clips at the evaluation points of a training run: each new checkpoint of a `train` job is
played for one deterministic episode by `mimic eval --video` into clips/eval_<step>.mp4 (and
its poster), which the ingest then copies into the database.

One render at a time, the newest checkpoint first (older ones are skipped when training
outpaces rendering), in its own process group that dies with the worker; the run's final
checkpoint is always rendered before the job is marked finished.
"""

import signal
import subprocess
import time
from pathlib import Path

from worker.ingest import checkpoint_step
from worker.processes import die_with_parent, kill_group


class EvalClips:
    def __init__(self, run_dir: Path, command: list[str], seconds: float, timeout_s: float):
        self.run_dir, self.command = run_dir, command
        self.seconds, self.timeout_s = seconds, timeout_s
        self.rendered: set[int] = set()
        self.proc: subprocess.Popen | None = None
        self.started = 0.0

    def _newest(self) -> tuple[int, Path] | None:
        folder = self.run_dir / "checkpoints"
        found = [(checkpoint_step(p.name), p) for p in folder.glob("ckpt_*.pt")]
        found = [(s, p) for s, p in found if s is not None]
        return max(found) if found else None

    def busy(self) -> bool:
        if self.proc is None:
            return False
        if self.proc.poll() is None and time.monotonic() - self.started < self.timeout_s:
            return True
        self.kill()
        return False

    def poll(self) -> bool:
        """Start a render of the newest unrendered checkpoint; True while one runs."""
        if self.busy():
            return True
        newest = self._newest()
        if newest is None or newest[0] in self.rendered:
            return False
        step, path = newest
        self.rendered.add(step)
        video = self.run_dir / "clips" / f"eval_{step:08d}.mp4"
        video.parent.mkdir(parents=True, exist_ok=True)
        args = [*self.command, "eval", str(path), "--episodes", "1", "--video", str(video)]
        args += ["--video-seconds", str(self.seconds)]
        with (self.run_dir / "eval_clips.log").open("ab") as log:
            self.proc = subprocess.Popen(
                args,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=die_with_parent,
            )
        self.started = time.monotonic()
        return True

    def kill(self) -> None:
        if self.proc is not None:
            kill_group(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            self.proc = None
