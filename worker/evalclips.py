"""Clips at the evaluation points of a training run: a checkpoint of a `train` job is played
for one deterministic episode by `mimic eval --video` into clips/eval_<step>.mp4 (and its
poster), which the ingest then copies into the database.

Each clip costs a fresh process that loads the engine and renders offscreen, so clips have
their own cadence and a budget per job (worker settings, documented in README "Service"):

- at most one render at a time, of the newest checkpoint (older ones are skipped when
  training outpaces rendering);
- a new clip only after `eval_clip_every` new checkpoints and `eval_clip_min_interval_s`
  seconds since the previous one started;
- at most `eval_clip_max` clips per job over all its attempts, one of them kept for the final
  checkpoint, which is always rendered before the job is marked finished;
- a checkpoint whose bytes equal those of the last one rendered is not rendered again.

Renders run in their own process group, which dies with the worker, under the run's memory
cap (and their memory counts towards the run's total: worker.quotas).
"""

import hashlib
import re
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from mimic.runs.rundir import RunDir
from worker.processes import kill_group, run_preexec

CLIP_NAME = re.compile(r"^eval_(\d+)$")


@dataclass(frozen=True)
class ClipCadence:
    min_interval_s: float = 0.0
    every: int = 1  # new checkpoints between clips
    max_clips: int = 10  # per job, the final checkpoint's included

    def due(self, new_checkpoints: int, since_last_s: float, made: int, final: bool) -> bool:
        """Whether the newest checkpoint gets a clip now."""
        if final:
            return made < self.max_clips
        return (
            made < self.max_clips - 1  # one is kept for the final checkpoint
            and new_checkpoints >= self.every
            and since_last_s >= self.min_interval_s
        )


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


class EvalClips:
    def __init__(
        self,
        run_dir: Path,
        command: list[str],
        seconds: float,
        timeout_s: float,
        cadence: ClipCadence,
        stored: set[str] = frozenset(),
        memory_limit_mb: int = 0,
    ):
        """`stored`: clip names the job already has in the database (earlier attempts);
        `memory_limit_mb`: each render's RLIMIT_DATA (0: none)."""
        self.run_dir, self.command = RunDir(run_dir), command
        self.preexec = run_preexec(memory_limit_mb)
        self.seconds, self.timeout_s, self.cadence = seconds, timeout_s, cadence
        names = stored | {p.stem for p in self.run_dir.clips.glob("eval_*.mp4")}
        self.rendered = {int(m.group(1)) for n in names if (m := CLIP_NAME.match(n))}
        self.seen: set[int] = set(self.rendered)  # checkpoint steps looked at so far
        self.last_step = max(self.rendered, default=-1)
        self.last_digest: str | None = None
        self.proc: subprocess.Popen | None = None
        self.started = float("-inf")

    def busy(self) -> bool:
        if self.proc is None:
            return False
        if self.proc.poll() is None and time.monotonic() - self.started < self.timeout_s:
            return True
        self.kill()
        return False

    def poll(self, final: bool = False) -> bool:
        """Start a render of the newest checkpoint if it is due (`final`: the run has ended
        and this is its last checkpoint); True while a render runs."""
        if self.busy():
            return True
        found = self.run_dir.checkpoint_files()
        self.seen.update(s for s, _ in found)
        if not found or found[-1][0] in self.rendered:
            return False
        step, path = found[-1]
        new = sum(1 for s in self.seen if s > self.last_step)
        since = time.monotonic() - self.started
        if not self.cadence.due(new, since, len(self.rendered), final):
            return False
        try:
            digest = file_digest(path)
        except FileNotFoundError:  # pruned by the run meanwhile
            return False
        self.last_step = step
        if digest == self.last_digest:
            return False  # the same weights as the clip before: nothing new to see
        self.last_digest = digest
        self.rendered.add(step)
        self._start(step, path)
        return True

    def _start(self, step: int, path: Path) -> None:
        video = self.run_dir.writable(self.run_dir.clip_file(f"eval_{step:08d}"))
        args = [*self.command, "eval", str(path), "--episodes", "1", "--video", str(video)]
        args += ["--video-seconds", str(self.seconds)]
        with self.run_dir.eval_clips_log.open("ab") as log:
            self.proc = subprocess.Popen(
                args,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=self.preexec,
            )
        self.started = time.monotonic()

    def kill(self) -> None:
        if self.proc is not None:
            kill_group(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            self.proc = None
