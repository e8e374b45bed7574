"""The API runs without the simulator and the learners: a process in which importing torch,
mujoco, gymnasium or numba raises ImportError imports every backend module, builds the app and
calls every route of every route module (each kind submitted, a motion uploaded and drawn)."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import importlib, importlib.abc, json, pkgutil, sys, warnings
from pathlib import Path

BLOCKED = ("torch", "mujoco", "gymnasium", "numba")
attempts = []

class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            attempts.append(name)
            raise ImportError(f"{name} is blocked: the API must not need it")
        return None

sys.meta_path.insert(0, Blocker())
warnings.simplefilter("ignore")

import yaml
import backend, backend.routes
from fastapi.testclient import TestClient

modules = [m.name for m in pkgutil.walk_packages(backend.__path__, "backend.")]
for name in modules:
    importlib.import_module(name)

from backend.app import create_app
from backend.auth import create_token
from backend.db import Database
from backend.settings import Settings

home, repo = Path(sys.argv[1]), Path(sys.argv[2])
settings = Settings(home=home, allowed_hosts=["testserver"])
db = Database(settings.db_url)
db.migrate()
app = create_app(settings, db)
c = TestClient(app, headers={"Authorization": "Bearer " + create_token(db, "t")})
called, statuses = set(), {}

def call(method, path, template, **kw):
    r = c.request(method, path, **kw)
    assert r.status_code < 500, (method, path, r.status_code, r.text)
    called.add((method, template))
    statuses.setdefault(f"{method} {template}", []).append(r.status_code)
    return r

call("GET", "/api/health", "/api/health")
call("GET", "/api/ready", "/api/ready")
kinds = [k["name"] for k in call("GET", "/api/kinds", "/api/kinds").json()]
for kind in kinds:  # each kind's config model validates (defaults or a 422 naming a field)
    call("POST", "/api/jobs", "/api/jobs", json={"kind": kind, "config": {}})
smoke = yaml.safe_load((repo / "configs" / "smoke_ppo.yaml").read_text())
r = call("POST", "/api/jobs", "/api/jobs", json={"kind": "train", "config": smoke})
assert r.status_code == 201, r.text
job = call("POST", "/api/jobs", "/api/jobs",
           json={"kind": "render", "config": {"motion": "walk"}}).json()["id"]
clip = (repo / "motions" / "humanoid3d_jump.txt").read_bytes()
r = call("POST", "/api/motions", "/api/motions", files={"file": ("tfjump.txt", clip)})
assert r.status_code == 201, r.text
exp = call("POST", "/api/experiments", "/api/experiments", json={"name": "tf"}).json()["id"]
call("POST", f"/api/jobs/{job}/cancel", "/api/jobs/{job_id}/cancel")
call("POST", f"/api/jobs/{job}/retry", "/api/jobs/{job_id}/retry")
call("POST", f"/api/jobs/{job}/cancel", "/api/jobs/{job_id}/cancel")
call("POST", f"/api/jobs/{job}/clone", "/api/jobs/{job_id}/clone", json={"overrides": {}})
call("PATCH", f"/api/experiments/{exp}", "/api/experiments/{experiment_id}",
     json={"notes": "n"})
sweep = call("POST", "/api/sweeps", "/api/sweeps", json={
    "base": {"kind": "synthetic", "config": {}}, "space": {"lr": [0.01, 0.02]},
    "objective": {"metric": "loss"}, "sampler": {"type": "grid"}}).json()["id"]
call("POST", f"/api/sweeps/{sweep}/cancel", "/api/sweeps/{sweep_id}/cancel")

values = {"job_id": job, "experiment_id": exp, "name": "tfjump",
          "clip_id": "0" * 32, "checkpoint_id": "0" * 32, "sweep_id": sweep}
# every route of every module in backend/routes, mounted under /api by create_app
route_modules = [importlib.import_module(m.name)
                 for m in pkgutil.iter_modules(backend.routes.__path__, "backend.routes.")]
routes = [(m, "/api" + r.path) for mod in route_modules for r in mod.router.routes
          for m in r.methods]
for method, path in routes:  # the rest: every GET, path parameters filled in
    if method == "GET" and (method, path) not in called:
        call(method, path.format(**values), path)
call("GET", "/api/motions/walk", "/api/motions/{name}")

seen = list(attempts)
try:  # the blocker itself works
    import mujoco  # noqa: F401
    probe = "imported"
except ImportError as e:
    probe = str(e)

missing = sorted(f"{m} {p}" for m, p in routes if (m, p) not in called)
print(json.dumps({
    "missing": missing,
    "route_modules": len(route_modules),
    "imported": len(modules),
    "attempts": seen,
    "probe": probe,
    "loaded": sorted(m for m in BLOCKED if m in sys.modules),
    "statuses": statuses,
}))
"""


def test_every_route_runs_with_torch_mujoco_gymnasium_numba_blocked(tmp_path):
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path / "home"), str(REPO)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-4000:]
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["missing"] == [], report
    assert report["route_modules"] >= 7, report
    assert report["probe"] == "mujoco is blocked: the API must not need it"
    assert report["attempts"] == [] and report["loaded"] == [], report
    assert report["imported"] >= 20  # backend's modules, routes included
    # the routes did their work, not only answered: a job was submitted, a clip uploaded
    assert 201 in report["statuses"]["POST /api/jobs"]
    assert report["statuses"]["GET /api/motions/{name}"] == [200, 200]
