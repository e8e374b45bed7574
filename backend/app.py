"""The FastAPI application: /api (token required except health/ready) and the dashboard."""

from fastapi import APIRouter, Depends, FastAPI, Request, Response
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.middleware.trustedhost import TrustedHostMiddleware

from backend.auth import Authenticate, require_token, signin
from backend.db import Database
from backend.gate import BodyReader, InflightGate, SecurityHeaders
from backend.limits import BodySizeLimit
from backend.queue import JobQueue
from backend.routes import (
    artifacts,
    dashboard,
    experiments,
    health,
    jobs,
    metrics,
    motions,
    policies,
    sweeps,
    workers,
)
from backend.settings import Settings
from backend.streams import StreamHub

MULTIPART_OVERHEAD = 64 * 1024  # boundaries and part headers around an upload

NOT_BUILT = """<!doctype html><title>MimicLab</title>
<p>The dashboard is not built. Run <code>make run</code> (or <code>make frontend</code>).
The API is described at <a href="/api/openapi.json">/api/openapi.json</a>.</p>"""


def create_app(
    settings: Settings | None = None, db: Database | None = None, queue: JobQueue | None = None
) -> FastAPI:
    settings = settings or Settings()
    app = FastAPI(
        title="MimicLab",
        version="0.1.0",
        description="Imitation-learning jobs on simulated characters: submit, follow, fetch.",
        openapi_url="/api/openapi.json",
        # no Swagger UI: it loads from a CDN, on the origin whose localStorage holds the token
        docs_url=None,
        redoc_url=None,
    )
    app.state.settings = settings
    # the home takes uploads and run directories, and readiness checks that it takes files
    settings.home.mkdir(mode=0o700, parents=True, exist_ok=True)
    app.state.db = db or Database.from_settings(settings)
    app.state.queue = queue or JobQueue(settings)
    app.state.streams = StreamHub(
        app.state.db, settings.sse_poll_s, settings.sse_max_streams_per_token
    )

    app.include_router(health.router, prefix="/api")
    app.include_router(signin, prefix="/api")  # public: a sign-in link's code is its credential
    protected = APIRouter(prefix="/api", dependencies=[Depends(require_token)])
    for module in (jobs, experiments, metrics, artifacts, motions, workers, policies, dashboard,
                   sweeps):  # fmt: skip
        protected.include_router(module.router)
    app.include_router(protected)

    dist = settings.frontend_dir
    if (dist / "index.html").exists():
        app.mount("/", StaticFiles(directory=dist, html=True), name="dashboard")
    else:

        @app.get("/", include_in_schema=False)
        def not_built() -> HTMLResponse:
            return HTMLResponse(NOT_BUILT)

    # A database that is busy or restarting is a 503 to retry, not a 500 (and not a reset
    # keep-alive connection).
    app.add_exception_handler(OperationalError, _database_unavailable)
    app.add_exception_handler(PoolTimeout, _database_unavailable)

    # Outermost last: security headers, trusted hosts, CORS, authentication (from the headers
    # alone), the body size limit, the body read with its deadline and JSON check, and only
    # then the in-flight gate: neither a client without a token nor a slow body holds a place.
    app.add_middleware(
        InflightGate, limit=settings.api_max_inflight, wait_s=settings.api_queue_timeout_s
    )
    app.add_middleware(BodyReader, timeout_s=settings.api_body_timeout_s)
    upload_limit = settings.max_upload_bytes + MULTIPART_OVERHEAD
    app.add_middleware(
        BodySizeLimit,
        default=settings.max_request_bytes,
        by_path={("POST", "/api/motions"): max(upload_limit, settings.max_request_bytes)},
    )
    app.add_middleware(Authenticate, db=app.state.db)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "PATCH"],
            allow_headers=["Authorization", "Content-Type", "Last-Event-ID", "Range"],
            expose_headers=["Content-Range", "Accept-Ranges"],
        )
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=settings.allowed_hosts)
    app.add_middleware(SecurityHeaders)
    return app


async def _database_unavailable(request: Request, exc: Exception) -> Response:
    detail = f"the database is unavailable or busy ({type(exc).__name__}); retry shortly"
    return JSONResponse({"detail": detail}, 503, headers={"Retry-After": "1"})
