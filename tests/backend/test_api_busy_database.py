"""A database that keeps its write lock past the busy timeout: writes answer 503 with
Retry-After (not 500), reads go on answering, and writes succeed again once the lock is free
(SQLite; another process holds the lock)."""

import subprocess
import sys
import warnings

warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")

from fastapi.testclient import TestClient  # noqa: E402

from backend.app import create_app  # noqa: E402
from backend.auth import create_token  # noqa: E402
from backend.db import Database  # noqa: E402
from backend.settings import Settings  # noqa: E402

HOLD = """
import sqlite3, sys
conn = sqlite3.connect(sys.argv[1], isolation_level=None)
conn.execute("BEGIN IMMEDIATE")
print("locked", flush=True)
sys.stdin.readline()
conn.execute("ROLLBACK")
"""


def test_a_held_write_lock_is_503_for_writes_and_reads_go_on(tmp_path):
    settings = Settings(home=tmp_path / "home", allowed_hosts=["testserver"])
    db = Database(settings.db_url, busy_timeout_s=0.3)
    db.migrate()
    auth = {"Authorization": f"Bearer {create_token(db, 't')}"}
    with TestClient(create_app(settings, db)) as client:
        assert client.get("/api/jobs", headers=auth).status_code == 200  # token used: no write
        holder = subprocess.Popen(
            [sys.executable, "-c", HOLD, str(settings.home / "mimiclab.db")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            assert holder.stdout.readline().strip() == "locked"
            r = client.post("/api/experiments", json={"name": "e"}, headers=auth)
            assert r.status_code == 503 and r.headers["retry-after"] == "1"
            assert "database is unavailable or busy" in r.json()["detail"]
            assert client.get("/api/jobs", headers=auth).status_code == 200
        finally:
            holder.communicate("\n", timeout=30)
        r = client.post("/api/experiments", json={"name": "e"}, headers=auth)
        assert r.status_code == 201, r.text
    db.dispose()
