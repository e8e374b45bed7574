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


@router.get("/ready", responses={503: {"description": "database or broker unreachable"}})
async def ready(request: Request) -> JSONResponse:
    checks: dict[str, str] = {}

    def database() -> None:
        with request.app.state.db.engine.connect() as conn:
            conn.execute(text("SELECT 1"))

    for name, probe in (("database", database), ("broker", request.app.state.queue.ping)):
        try:
            await run_in_threadpool(probe)
            checks[name] = "ok"
        except Exception as e:
            checks[name] = f"unreachable: {type(e).__name__}: {e}"[:300]
    ok = all(v == "ok" for v in checks.values())
    return JSONResponse({"status": "ok" if ok else "unavailable", **checks}, 200 if ok else 503)
