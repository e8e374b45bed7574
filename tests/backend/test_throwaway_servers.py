"""The tests' own PostgreSQL and Redis (backend/throwaway_servers.py): on free loopback ports,
never the machine's 5432/6379 unless MIMICLAB_TEST_* say so, gone with the process that
started them, even when it is killed."""

import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import psycopg
import pytest
import redis

from backend import testing
from backend.testing import wait_for
from backend.throwaway_servers import PostgresServer, RedisServer


def alive(pid: int) -> bool:
    """Running, not a zombie left for its reaper."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except FileNotFoundError:
        return False


def test_postgres_is_its_own_server_on_loopback_and_leaves_nothing():
    server = PostgresServer()
    server.start()
    try:
        admin = server.url.replace("+psycopg", "")
        with psycopg.connect(admin, autocommit=True) as conn:
            assert conn.execute("SELECT inet_server_port()").fetchone()[0] == server.port != 5432
            assert conn.execute("SHOW listen_addresses").fetchone()[0] == "127.0.0.1"
            assert conn.execute("SHOW data_directory").fetchone()[0] == str(server.data)
            conn.execute('CREATE DATABASE "made_here"')  # the tests make databases on it
    finally:
        server.close()
    assert not server.root.exists() and not alive(server.proc.pid)
    with pytest.raises(psycopg.OperationalError):
        psycopg.connect(admin, connect_timeout=2)


def test_redis_is_its_own_server_and_a_crash_loses_its_data():
    server = RedisServer()
    server.start()
    try:
        client = redis.Redis.from_url(server.url)
        assert client.config_get("port") == {"port": str(server.port)} != {"port": "6379"}
        client.set("k", "v")
        server.crash()
        server.start()  # on the same port, as the restart tests do
        assert redis.Redis.from_url(server.url).get("k") is None
    finally:
        server.close()
    assert not server.root.exists() and not alive(server.proc.pid)


def test_servers_end_with_a_killed_parent():
    """A pytest killed by SIGKILL runs no teardown; its servers still go."""
    script = textwrap.dedent(
        """
        import sys, time
        from backend.throwaway_servers import PostgresServer, RedisServer
        servers = [PostgresServer(), RedisServer()]
        for s in servers:
            s.start()
        print(*[s.proc.pid for s in servers], *[s.root for s in servers], flush=True)
        time.sleep(600)
        """
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    pg_pid, redis_pid, *roots = parent.stdout.readline().split()
    assert alive(int(pg_pid)) and alive(int(redis_pid))
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    wait_for(lambda: not alive(int(pg_pid)) and not alive(int(redis_pid)), 30, "servers to end")
    for root in roots:  # no teardown ran: the throwaway folders stay behind
        shutil.rmtree(root)


def test_the_machines_servers_only_when_the_variables_name_them(monkeypatch):
    monkeypatch.delenv("MIMICLAB_TEST_PG", raising=False)
    monkeypatch.delenv("MIMICLAB_TEST_REDIS", raising=False)
    assert ":5432/" not in testing.pg_url() and not testing.redis_url().endswith(":6379")
    assert testing.PG_URL == testing.pg_url() and testing.REDIS_URL == testing.redis_url()
    monkeypatch.setenv("MIMICLAB_TEST_PG", "postgresql+psycopg://postgres@db.example:5432/test")
    monkeypatch.setenv("MIMICLAB_TEST_REDIS", "redis://cache.example:6379")
    assert testing.pg_url() == "postgresql+psycopg://postgres@db.example:5432/test"
    assert testing.REDIS_URL == "redis://cache.example:6379"


def test_a_missing_redis_server_is_named_with_the_way_out(monkeypatch, tmp_path):
    folders = set(Path(tempfile.gettempdir()).glob("mimiclab-test-redis-*"))
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(RuntimeError, match="redis-server is not installed.*MIMICLAB_TEST_REDIS"):
        RedisServer()
    assert set(Path(tempfile.gettempdir()).glob("mimiclab-test-redis-*")) == folders
