"""scripts/check_prereqs.sh, which `make test` runs first: silent when the system has what the
tests need, else one line naming each missing package."""

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "check_prereqs.sh"


def path_without(tmp_path: Path, *hidden: str) -> str:
    """A PATH with every program of this one but the hidden ones (links in one folder)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for folder in os.environ["PATH"].split(os.pathsep):
        if not os.path.isdir(folder):
            continue
        for entry in os.scandir(folder):
            link = bin_dir / entry.name
            if entry.name not in hidden and not link.exists() and os.access(entry.path, os.X_OK):
                link.symlink_to(entry.path)
    return str(bin_dir)


def check(path: str, *args: str, **env: str) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if not k.startswith("MIMICLAB_TEST_")}
    return subprocess.run(
        ["bash", str(SCRIPT), *args],
        env={**full, "PATH": path, **env},
        capture_output=True,
        text=True,
    )


def test_this_machine_has_everything():
    done = check(os.environ["PATH"])
    assert (done.returncode, done.stdout, done.stderr) == (0, "", "")


def test_missing_programs_are_named_in_one_line(tmp_path):
    done = check(path_without(tmp_path, "redis-server", "chromium", "chromium-browser"))
    assert done.returncode == 1 and done.stdout == ""
    assert done.stderr.count("\n") == 1
    assert done.stderr.startswith("missing: redis-server chromium — apt-get install ")


def test_a_named_server_needs_no_binaries(tmp_path):
    path = path_without(tmp_path, "redis-server")
    assert check(path, MIMICLAB_TEST_REDIS="redis://127.0.0.1:1").returncode == 0
    assert "redis-server" in check(path).stderr


def test_packages_mode_prints_only_names(tmp_path):
    done = check(path_without(tmp_path, "docker-compose"), "--packages")
    assert (done.returncode, done.stdout, done.stderr) == (1, "docker-compose\n", "")
