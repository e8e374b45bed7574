"""A run's memory (run_memory_limit_mb): each process is capped by RLIMIT_DATA (an allocation
past it fails inside the run), renders included, and the processes of a run together are
measured against it, so many processes under the cap each cannot hold more than it.
Real processes throughout."""

import os
import signal
import subprocess
import sys
import time

from mimic.jobs.runner import run_job
from mimic.runs.context import EXIT_BAD_CONFIG
from mimic.runs.rundir import RunDir
from worker.evalclips import ClipCadence, EvalClips
from worker.ingest import RunIngest
from worker.processes import run_preexec
from worker.quotas import RunQuotas, group_rss

ALLOCATE = "import sys; b = bytearray(400 << 20); b[::4096] = b'x' * len(b[::4096]); print('ok')"
# a parent that forks 3 children, each (and itself) holding 120 MiB, then waits
HOLD = (
    "import os, time\n"
    "for _ in range(3):\n"
    "    if os.fork() == 0:\n"
    "        break\n"
    "b = bytearray(120 << 20); b[::4096] = b'x' * len(b[::4096])\n"
    "open(f'{os.getpid()}.ready', 'w').close()\n"
    "time.sleep(120)\n"
)


def run(limit_mb: int) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", ALLOCATE],
        preexec_fn=run_preexec(limit_mb),
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_an_allocation_past_the_cap_fails_in_the_run():
    capped = run(200)
    assert capped.returncode == 1 and "MemoryError" in capped.stderr
    free = run(0)
    assert free.returncode == 0 and free.stdout.strip() == "ok"


def test_the_processes_of_a_run_count_together(tmp_path, db):
    # 4 processes of 120 MiB each: every one under a 300 MiB cap, together far over it
    group = subprocess.Popen(
        [sys.executable, "-c", HOLD], cwd=tmp_path, start_new_session=True,
        preexec_fn=run_preexec(300),
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while len(list(tmp_path.glob("*.ready"))) < 4:
            assert time.monotonic() < deadline and group.poll() is None, "the group did not start"
            time.sleep(0.05)
        assert group_rss({group.pid}) > 4 * 120 << 20
        assert group_rss({os.getpid()}) < 4 * 120 << 20  # not this process's group
        ingest = RunIngest(db, 1, tmp_path)
        quotas = RunQuotas(tmp_path, 0, 0, 0, 300 << 20)
        why = quotas.exceeded(ingest, {group.pid})
        assert why is not None and "more than run_memory_limit_mb = 300" in why
        assert RunQuotas(tmp_path, 0, 0, 0, 1 << 30).exceeded(ingest, {group.pid}) is None
    finally:
        os.killpg(group.pid, signal.SIGKILL)
        group.wait()


def test_a_render_runs_under_the_cap(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "ckpt_00000001.pt").write_bytes(b"w")
    show = "import resource; print('limit', resource.getrlimit(resource.RLIMIT_DATA)[0] >> 20)"
    clips = EvalClips(
        tmp_path, [sys.executable, "-c", show], 1.0, 60, ClipCadence(), memory_limit_mb=321
    )
    assert clips.poll(final=True)
    clips.proc.wait(60)
    assert "limit 321" in (tmp_path / "eval_clips.log").read_text()


def test_a_run_refuses_more_env_workers_than_its_cores(tmp_path, capsys):
    cores = len(os.sched_getaffinity(0))
    rollout = {"num_envs": cores + 1, "num_workers": cores + 1}
    RunDir(tmp_path).write_job("train", {"rollout": rollout})
    assert run_job(tmp_path) == EXIT_BAD_CONFIG
    out = capsys.readouterr().out
    assert f"rollout.num_workers: {cores + 1} env worker processes" in out
    assert f"more than the {cores} CPU cores of this machine" in out
