"""Every /api route but health and ready needs a valid bearer token; tokens are stored hashed;
the host and CORS allowlists hold."""

import re

from sqlalchemy import select

from backend.models import ApiToken


def concrete(path: str) -> str:
    """A path template with placeholders filled in (ids that need not exist)."""
    path = re.sub(r"\{(clip_id|checkpoint_id)\}", "0" * 32, path)
    path = path.replace("{name}", "walk")
    return re.sub(r"\{[a-z_]+\}", "1", path)


def test_every_protected_route_rejects_missing_and_bad_tokens(sqlite_service):
    svc = sqlite_service
    schema = svc.client.get("/api/openapi.json").json()
    checked = 0
    for path, ops in schema["paths"].items():
        for method in ops:
            url = concrete(path)
            if path in ("/api/health", "/api/ready", "/api/auth/exchange"):
                continue  # (the exchange's code is its credential: tested below)
            r = svc.client.request(method.upper(), url)
            assert r.status_code == 401, (method, path, r.status_code)
            assert r.headers["www-authenticate"] == "Bearer"
            r = svc.client.request(
                method.upper(), url, headers={"Authorization": "Bearer mlt_not-a-token"}
            )
            assert r.status_code == 401, (method, path)
            checked += 1
    assert checked >= 20


def test_health_and_ready_need_no_token(sqlite_service):
    assert sqlite_service.client.get("/api/health").json() == {"status": "ok"}
    ready = sqlite_service.client.get("/api/ready")
    assert ready.status_code == 200
    assert ready.json() == {"status": "ok", "database": "ok", "broker": "ok", "home": "ok"}


def test_tokens_are_stored_as_digests_only(sqlite_service):
    svc = sqlite_service
    assert svc.get("/api/jobs").status_code == 200
    with svc.db.session() as s:
        rows = s.scalars(select(ApiToken)).all()
    assert len(rows) == 1
    assert rows[0].token_hash != svc.token and svc.token not in rows[0].token_hash
    assert len(rows[0].token_hash) == 64
    assert rows[0].last_used_at is not None  # the request above used it


def test_untrusted_host_is_refused(sqlite_service):
    r = sqlite_service.client.get("/api/health", headers={"Host": "evil.example"})
    assert r.status_code == 400


def test_cors_allows_only_listed_origins(tmp_path):
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.db import Database
    from backend.settings import Settings

    settings = Settings(
        home=tmp_path, allowed_hosts=["testserver"], cors_origins=["http://dash.local"]
    )
    db = Database(settings.db_url)
    db.migrate()
    client = TestClient(create_app(settings, db))
    pre = {
        "Access-Control-Request-Method": "GET",
        "Access-Control-Request-Headers": "authorization",
    }
    ok = client.options("/api/jobs", headers={"Origin": "http://dash.local", **pre})
    assert ok.headers["access-control-allow-origin"] == "http://dash.local"
    bad = client.options("/api/jobs", headers={"Origin": "http://other.local", **pre})
    assert "access-control-allow-origin" not in bad.headers
    db.dispose()


def test_a_sign_in_code_is_exchanged_once_for_a_token(sqlite_service):
    from datetime import timedelta

    from backend.auth import create_signin_code

    client, db = sqlite_service.client, sqlite_service.db
    code = create_signin_code(db, "dashboard")
    assert not code.startswith("mlt_")
    assert client.get("/api/jobs", headers={"Authorization": f"Bearer {code}"}).status_code == 401
    r = client.post("/api/auth/exchange", json={"code": code})
    assert r.status_code == 200, r.text
    token = r.json()["token"]
    assert client.get("/api/jobs", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    again = client.post("/api/auth/exchange", json={"code": code})
    assert again.status_code == 401 and "already used or expired" in again.json()["detail"]
    expired = create_signin_code(db, "dashboard", ttl=timedelta(seconds=-1))
    assert client.post("/api/auth/exchange", json={"code": expired}).status_code == 401
    assert client.post("/api/auth/exchange", json={"code": "mlc_guess"}).status_code == 401
    assert client.post("/api/auth/exchange", json={}).status_code == 422
