"""`mimiclab token create|list|revoke` and `mimiclab prune` against the service's own
database: a revoked token is refused by the very next request; prune applies the checkpoint
retention settings to checkpoints stored before retention existed."""

import hashlib

import pytest
from sqlalchemy import select

from backend import lifecycle
from backend.cli import main
from backend.models import Checkpoint


@pytest.fixture
def cli_env(service, monkeypatch):
    """The CLI reads its settings from the environment: point it at the service's database."""
    for name in ("DATABASE_URL", "MIMICLAB_DATABASE_URL"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("MIMICLAB_HOME", str(service.settings.home))
    if service.settings.database_url:
        monkeypatch.setenv("DATABASE_URL", service.settings.database_url)
    return service


def run(capsys, *argv) -> tuple[int, str, str]:
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_create_list_revoke_and_the_api_refuses_at_once(cli_env, capsys):
    svc = cli_env
    rc, out, _ = run(capsys, "token", "create", "--name", "ci-bot")
    assert rc == 0
    token = out.splitlines()[-1]
    headers = {"Authorization": f"Bearer {token}"}
    assert svc.client.get("/api/jobs", headers=headers).status_code == 200

    rc, out, _ = run(capsys, "token", "list")
    assert rc == 0
    row = next(line for line in out.splitlines() if "ci-bot" in line)
    assert token[:10] + "..." in row and row.endswith("active")
    assert token not in out  # only the prefix is ever shown again
    token_id = row.split()[0]

    rc, out, _ = run(capsys, "token", "revoke", token[:10])
    assert rc == 0 and f"token {token_id} ('ci-bot'" in out
    r = svc.client.get("/api/jobs", headers=headers)
    assert r.status_code == 401 and r.json()["detail"] == "invalid or revoked token"
    assert svc.get("/api/jobs").status_code == 200  # the other token still works

    rc, out, _ = run(capsys, "token", "list")
    assert "ci-bot" not in out
    rc, out, _ = run(capsys, "token", "list", "--all")
    assert "revoked" in next(line for line in out.splitlines() if "ci-bot" in line)


def test_revoke_says_what_is_wrong_and_changes_nothing(cli_env, capsys):
    svc = cli_env
    rc, _, err = run(capsys, "token", "revoke", "999")
    assert rc == 2 and "no token '999'" in err
    rc, _, err = run(capsys, "token", "revoke", "ci-bot")
    assert rc == 2 and "expected a token id or a token prefix" in err
    rc, _, err = run(capsys, "token", "revoke", svc.token[:10] + "-not-the-token")
    assert rc == 2 and "no token" in err
    assert svc.get("/api/jobs").status_code == 200
    rc, _, _ = run(capsys, "token", "revoke", svc.token)  # the whole token names it too
    assert rc == 0
    rc, _, err = run(capsys, "token", "revoke", svc.token)
    assert rc == 2 and "already revoked" in err
    assert svc.get("/api/jobs").status_code == 401


def test_prune_applies_the_retention_settings_to_stored_checkpoints(cli_env, capsys, monkeypatch):
    svc = cli_env
    monkeypatch.setenv("MIMICLAB_CHECKPOINT_KEEP_LAST", "2")
    monkeypatch.setenv("MIMICLAB_CHECKPOINT_KEEP_EVERY", "3")
    with svc.db.session() as s:
        job_id = lifecycle.create_job(s, "train", {}, max_attempts=1).id
        for seq in range(1, 7):
            data = bytes(1 << 19)  # 0.5 MiB each
            digest = hashlib.sha256(data).hexdigest()
            name = f"ckpt_{seq:08d}.pt"
            s.add(Checkpoint(job_id=job_id, step=seq, seq=seq, filename=name, size=len(data),
                             sha256=digest, data=data))  # fmt: skip
        s.flush()
        first = s.scalar(select(Checkpoint.id).where(Checkpoint.seq == 1))
        # a queued job that names the first one keeps it
        config = {"source": f"/x/artifacts/checkpoints/{first}.pt"}
        lifecycle.create_job(s, "evaluate", config, max_attempts=1)

    def seqs() -> list[int]:
        with svc.db.session() as s:
            return list(s.scalars(select(Checkpoint.seq).order_by(Checkpoint.seq)))

    rc, out, _ = run(capsys, "prune", "--dry-run")
    assert rc == 0 and out.strip() == "would delete 2 checkpoints (1.0 MiB)"
    assert seqs() == [1, 2, 3, 4, 5, 6]
    rc, out, _ = run(capsys, "prune")
    assert rc == 0 and out.strip() == "deleted 2 checkpoints (1.0 MiB)"
    assert seqs() == [1, 3, 5, 6]  # pinned, every third, the newest two
    rc, out, _ = run(capsys, "prune")
    assert out.strip() == "deleted 0 checkpoints (0.0 MiB)"
