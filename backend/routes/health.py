"""Liveness and readiness; the only routes that need no token."""

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from sqlalchemy import text

router = APIRouter(tags=["health"])


@router.get("/health")
async def health() -> dict[str, str]:
    """Answers from the event loop: no thread or database, so it answers under any load."""
    return {"status": "ok"}


@router.get(
    "/ready", responses={503: {"description": "database, broker or `serve`'s worker unavailable"}}
)
async def ready(request: Request) -> JSONResponse:
    checks: dict[str, str] = {}

    def database() -> None:
        with request.app.state.db.engine.connect() as conn:
            conn.execute(text("SELECT 1"))

    probes = [("database", database), ("broker", request.app.state.queue.ping)]
    keeper = getattr(request.app.state, "worker_keeper", None)  # `serve` runs a worker

    def worker() -> None:
        status = keeper.status()
        if status != "ok":
            raise RuntimeError(status)

    if keeper is not None:
        probes.append(("worker", worker))
    for name, probe in probes:
        try:
            await run_in_threadpool(probe)
            checks[name] = "ok"
        except Exception as e:
            reason = str(e) if name == "worker" else f"unreachable: {type(e).__name__}: {e}"
            checks[name] = reason[:300]
    ok = all(v == "ok" for v in checks.values())
    return JSONResponse({"status": "ok" if ok else "unavailable", **checks}, 200 if ok else 503)
