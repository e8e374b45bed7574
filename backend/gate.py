"""ASGI middleware that keeps the API answering under load and hostile input.

InflightGate: at most `limit` API requests are served at once; the rest wait in the event
loop, holding no thread and no database connection, and get 503 with Retry-After when their
turn has not come within `wait_s`. Without it, a burst larger than the thread pool deadlocks:
requests holding a pooled connection wait for a thread to serialise their response while
every thread waits for a connection. A request leaves the gate when its response starts, so
a live stream (SSE) does not hold a place. Liveness and readiness are never gated.

BodyReader: a request's whole body is read before the gate, within `timeout_s` (408 after
it), so a client that trickles its body holds no place of the gate. A JSON body must be
standard JSON (no NaN or Infinity, nor a number like 1e999 that parses to one: no response
can echo them back and no database column takes them) nested at most MAX_DEPTH deep;
otherwise 422, before anything parses it again. The size limit (backend/limits.py) applies
while it streams in, and authentication (backend/auth.py) comes before either.

SecurityHeaders: the dashboard's content policy and the usual anti-framing, anti-sniffing
and referrer headers on every response.
"""

import asyncio
import json
import math
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_DEPTH = 64
UNGATED = frozenset({"/api/health", "/api/ready"})


async def send_json(send: Send, status: int, detail: Any, headers: dict[str, str] | None = None):
    body = json.dumps({"detail": detail}).encode()
    raw = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(body))]
    raw += [(k.encode(), v.encode()) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": raw})
    await send({"type": "http.response.body", "body": body})


class InflightGate:
    def __init__(self, app: ASGIApp, limit: int, wait_s: float):
        self.app, self.limit, self.wait_s = app, limit, wait_s
        self._sem: asyncio.Semaphore | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    def semaphore(self) -> asyncio.Semaphore:
        loop = asyncio.get_running_loop()
        if self._loop is not loop:  # (a test client may run each request in a new loop)
            self._sem, self._loop = asyncio.Semaphore(self.limit), loop
        return self._sem

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        path = scope.get("path", "")
        if scope["type"] != "http" or not path.startswith("/api/") or path in UNGATED:
            await self.app(scope, receive, send)
            return
        sem = self.semaphore()
        try:
            await asyncio.wait_for(sem.acquire(), self.wait_s)
        except TimeoutError:
            msg = f"the server is busy ({self.limit} requests in progress); retry shortly"
            await send_json(send, 503, msg, {"retry-after": "1"})
            return
        held = True

        def release() -> None:
            nonlocal held
            if held:
                held = False
                sem.release()

        async def send_and_release(message: Message) -> None:
            if message["type"] == "http.response.start":
                release()
            await send(message)

        try:
            await self.app(scope, receive, send_and_release)
        finally:
            release()


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not valid JSON (use null or a finite number)")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e999: valid JSON, but it parses to infinity
        raise ValueError(f"{text[:40]} is out of range of a double (use a finite number)")
    return value


def json_problem(body: bytes) -> str | None:
    """Why body is not acceptable JSON, or None."""
    try:
        doc = json.loads(body, parse_float=_finite_float, parse_constant=_reject_constant)
    except RecursionError:
        return f"JSON nested too deeply (the limit is {MAX_DEPTH} levels)"
    except ValueError as e:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        return str(e)
    stack = [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict | list):
            if depth > MAX_DEPTH:
                return f"JSON nested too deeply (the limit is {MAX_DEPTH} levels)"
            items = value.values() if isinstance(value, dict) else value
            stack.extend((v, depth + 1) for v in items)
    return None


def _is_json(scope: Scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"content-type":
            media = value.split(b";")[0].strip().lower()
            return media == b"application/json" or media.endswith(b"+json")
    return False


def _has_body(scope: Scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"transfer-encoding" or (name == b"content-length" and value.strip() != b"0"):
            return True
    return False


class BodyReader:
    def __init__(self, app: ASGIApp, timeout_s: float):
        self.app, self.timeout_s = app, timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not _has_body(scope):
            await self.app(scope, receive, send)
            return
        chunks, more = [], True
        try:
            async with asyncio.timeout(self.timeout_s):
                while more:
                    message = await receive()
                    if message["type"] != "http.request":
                        return  # the client went away
                    chunks.append(message.get("body", b""))
                    more = message.get("more_body", False)
        except TimeoutError:
            msg = f"the request body did not arrive within {self.timeout_s:g} s"
            await send_json(send, 408, msg, {"connection": "close"})
            return
        body = b"".join(chunks)
        problem = json_problem(body) if body and _is_json(scope) else None
        if problem:
            detail = [{"loc": ["body"], "msg": problem, "type": "json_invalid"}]
            await send_json(send, 422, detail)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


CSP = (
    "default-src 'self'; img-src 'self' data: blob:; media-src 'self' blob:; "
    "style-src 'self' 'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'; "
    "base-uri 'none'; form-action 'self'"
)
HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
]


class SecurityHeaders:
    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        extra = [*HEADERS, (b"content-security-policy", CSP.encode())]

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [*message.get("headers", []), *extra]
            await send(message)

        await self.app(scope, receive, with_headers)
