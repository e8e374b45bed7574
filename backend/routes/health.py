"""Liveness and readiness; the only routes that need no token.

Readiness is checked at most once per READY_TTL_S, one check at a time, and every request
meanwhile gets that answer: a crowd of unauthenticated probes costs the database, the broker
and the thread pool one check a second, not one each.
"""

import asyncio
import threading
import time
from concurrent.futures import Future

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from sqlalchemy import text

from backend.settings import unwritable

router = APIRouter(tags=["health"])
READY_TTL_S = 1.0


@router.get("/health")
async def health() -> dict[str, str]:
    """Answers from the event loop: no thread or database, so it answers under any load."""
    return {"status": "ok"}


class Readiness:
    """The last answer and its time; the check under way, which every caller meanwhile
    awaits (a thread-safe future: a test client may run each request in its own loop)."""

    def __init__(self) -> None:
        self.answer: tuple[dict[str, str], bool] | None = None
        self.at = float("-inf")
        self._pending: Future | None = None
        self._mutex = threading.Lock()

    async def get(self, state) -> tuple[dict[str, str], bool]:
        if self.answer is not None and time.monotonic() - self.at < READY_TTL_S:
            return self.answer
        with self._mutex:
            mine = self._pending is None
            if mine:
                self._pending = Future()
            pending = self._pending
        if mine:
            try:
                self.answer = await check(state)
                self.at = time.monotonic()
                pending.set_result(self.answer)
            except BaseException as e:
                pending.set_exception(e)
                raise
            finally:
                with self._mutex:
                    self._pending = None
        return await asyncio.wrap_future(pending)


async def check(state) -> tuple[dict[str, str], bool]:
    checks: dict[str, str] = {}

    def database() -> None:
        with state.db.engine.connect() as conn:
            conn.execute(text("SELECT 1"))

    def home() -> None:
        # runs are written under the home: a home that takes no file fails every run
        runs = state.settings.runs_dir
        for folder in (state.settings.home, *([runs] if runs.is_dir() else [])):
            if why := unwritable(folder):
                raise RuntimeError(f"not writable: {why}")

    probes = [("database", database), ("broker", state.queue.ping), ("home", home)]
    keeper = getattr(state, "worker_keeper", None)  # `serve` runs a worker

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
            own = name in ("worker", "home")
            reason = str(e) if own else f"unreachable: {type(e).__name__}: {e}"
            checks[name] = reason[:300]
    return checks, all(v == "ok" for v in checks.values())


@router.get(
    "/ready",
    responses={503: {"description": "database, broker, home or `serve`'s worker unavailable"}},
)
async def ready(request: Request) -> JSONResponse:
    state = request.app.state
    if not hasattr(state, "readiness"):
        state.readiness = Readiness()
    checks, ok = await state.readiness.get(state)
    return JSONResponse({"status": "ok" if ok else "unavailable", **checks}, 200 if ok else 503)
