"""docker-compose.yml validates offline with Debian's docker-compose 1.29 (no engine runs here)
and holds what a deployment needs: healthchecks, a prestart migration, a non-evicting Redis."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

COMPOSE = Path(__file__).resolve().parents[2] / "docker-compose.yml"
pytestmark = pytest.mark.skipif(
    shutil.which("docker-compose") is None, reason="docker-compose is not installed"
)


def config(env_extra: dict) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "POSTGRES_PASSWORD"} | env_extra
    return subprocess.run(
        ["docker-compose", "-f", str(COMPOSE), "config"], env=env, capture_output=True, text=True
    )


def test_compose_file_validates_and_wires_the_services():
    out = config({"POSTGRES_PASSWORD": "s3cret"})
    assert out.returncode == 0, out.stderr
    resolved = yaml.safe_load(out.stdout)
    services = resolved["services"]
    assert set(services) == {"postgres", "redis", "prestart", "api", "worker", "gpu-worker"}
    gpu = services["gpu-worker"]  # the gpu queue's consumer, started with --profile gpu
    assert gpu["profiles"] == ["gpu"]
    assert gpu["command"] == ["mimiclab", "worker", "--queues", "gpu"]
    devices = gpu["deploy"]["resources"]["reservations"]["devices"]
    assert devices[0]["capabilities"] == ["gpu"]
    for name in ("postgres", "redis", "api", "worker"):
        assert "healthcheck" in services[name], name
    assert services["prestart"]["command"] == ["mimiclab", "migrate"]
    for name in ("api", "worker"):
        deps = services[name]["depends_on"]
        assert deps["prestart"]["condition"] == "service_completed_successfully"
        env = services[name]["environment"]
        assert env["DATABASE_URL"].startswith("postgresql+psycopg://mimiclab:s3cret@postgres")
        assert env["BROKER_URL"] == "redis://redis:6379/0"
    assert "noeviction" in services["redis"]["command"]


def test_compose_refuses_to_run_without_a_database_password():
    out = config({})
    assert out.returncode != 0 and "POSTGRES_PASSWORD" in out.stderr


def test_the_image_holds_the_folders_the_api_serves_from():
    """No engine here to build it: the Dockerfile's COPY lines name motions, configs and the
    shipped policies (GET /api/policies lists policies/)."""
    copied = {
        line.split()[1]
        for line in (COMPOSE.parent / "Dockerfile").read_text().splitlines()
        if line.startswith("COPY ") and "--from" not in line
    }
    assert {"motions", "configs", "policies"} <= copied
