"""The list of routers the application includes.

Each entry names a module exposing ``router`` (a :class:`fastapi.APIRouter` carrying its own
full prefix, e.g. ``/api/studies``). To add a resource, write ``server/api/routes/<name>.py`` and
append its module name here.
"""

from __future__ import annotations

import importlib

from fastapi import APIRouter

#: Router modules, in the order their routes are matched.
ROUTERS: tuple[str, ...] = (
    "server.api.routes.studies",
    "server.api.routes.session",
    "server.api.routes.media",
    "server.api.routes.constants",
    # Researcher side (auth engineer):
    "server.api.routes.auth",
    "server.api.routes.admin",
    # Live sandbox (page, websocket, downloads, 3D replays):
    "server.api.routes.sandbox",
)


def build_router(modules: tuple[str, ...] = ROUTERS) -> APIRouter:
    """One router including every module's ``router``."""
    api_router = APIRouter()
    for name in modules:
        api_router.include_router(importlib.import_module(name).router)
    return api_router
