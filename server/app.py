"""The application factory: :func:`create_app`.

``create_app(settings)`` builds the FastAPI app: the database (``app.state.db``), the settings
(``app.state.settings``), the rate limiters, every router listed in
:data:`server.api.main.ROUTERS`, the one exception handler that answers domain refusals
(:class:`server.errors.Refused`: ``{"detail": message}`` with the refusal's status), the static
files under ``/static`` and the two pages
(``/study/{slug}`` → ``static/participant/index.html``, ``/dashboard`` →
``static/dashboard/index.html``; a plain 404 page while a file is missing). At startup (the
lifespan) the database is upgraded to the newest migration, so an existing database upgrades in
place.
"""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any, AsyncIterator, Optional

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from server.api.main import ROUTERS, build_router
from server.db import Database, upgrade
from server.errors import Refused, refusal_response
from server.models import utcnow
from server.ratelimit import TokenBuckets
from server.sandbox.runtime import start_sandbox
from server.settings import Settings

log = logging.getLogger(__name__)

_MISSING_PAGE = """<!doctype html><html lang="en"><meta charset="utf-8"><title>Not found</title>
<body><h1>Not found</h1><p>{what} is not available on this server.</p></body></html>"""


class ReceivedAtMiddleware:
    """Stamps every HTTP request with the server's clock on arrival (``scope["socnav_received_at"]``)."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            scope["socnav_received_at"] = utcnow()
        await self.app(scope, receive, send)


def _page(path: Path, what: str) -> FileResponse | HTMLResponse:
    if path.is_file():
        return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})
    return HTMLResponse(_MISSING_PAGE.format(what=what), status_code=404)


def create_app(settings: Optional[Settings] = None, *, database: Optional[Database] = None,
               upgrade_on_startup: bool = True,
               routers: tuple[APIRouter, ...] = ROUTERS) -> FastAPI:
    """The study server application.

    Args:
        settings: configuration (default: :class:`Settings` from the environment).
        database: an existing :class:`Database` to use (default: one made from ``settings``).
        upgrade_on_startup: run the migrations in the lifespan.
        routers: the routers to include (default: :data:`server.api.main.ROUTERS`).
    """
    settings = settings or Settings()
    settings.ensure_dirs()
    db = database or Database.from_settings(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if upgrade_on_startup:
            await run_in_threadpool(upgrade, db)
        log.info("study server ready (database %s)", db.url.render_as_string(hide_password=True))
        sandbox = await run_in_threadpool(start_sandbox, app)  # sandbox sessions + viser
        try:
            yield
        finally:
            await run_in_threadpool(sandbox.stop)
            if database is None:
                db.dispose()

    app = FastAPI(title="socnav study server", version="1", lifespan=lifespan,
                  docs_url="/api/docs", openapi_url="/api/openapi.json", redoc_url=None)
    app.state.settings = settings
    app.state.db = db
    app.state.answer_limiter = TokenBuckets(settings.answer_rate_per_s, settings.answer_burst)
    # Presentation reports are rate-limited like answers, in buckets of their own.
    app.state.presentation_limiter = TokenBuckets(settings.answer_rate_per_s, settings.answer_burst)
    app.state.enrol_limiter = TokenBuckets(settings.enrol_rate_per_s, settings.enrol_burst)
    app.add_middleware(ReceivedAtMiddleware)
    app.add_exception_handler(Refused, refusal_response)
    app.include_router(build_router(routers))

    @app.get("/api/health", tags=["health"])
    def health() -> dict[str, str]:
        """Liveness: ``{"status": "ok"}``."""
        return {"status": "ok"}

    static_dir = settings.static_dir
    app.mount("/static", StaticFiles(directory=static_dir, check_dir=False), name="static")

    @app.get("/study/{slug}", include_in_schema=False)
    def participant_page(slug: str) -> Any:
        return _page(static_dir / "participant" / "index.html", "The participant page")

    @app.get("/dashboard", include_in_schema=False)
    def dashboard_page() -> Any:
        return _page(static_dir / "dashboard" / "index.html", "The dashboard")

    @app.get("/", include_in_schema=False)
    def root() -> RedirectResponse:
        return RedirectResponse("/dashboard")

    return app
