"""The constants the browser pages share with the server (public, no data):

- ``GET /api/constants`` — ``{"palette": [[r, g, b], ...], "slug_pattern": "^...$"}``: the
  agent colours of :data:`server.presentation.PALETTE` (0-255 channels; agent ``i`` gets
  ``palette[i % len]``) and the rule a new study's slug must match (the pattern of
  :class:`server.schemas.StudyCreate`'s ``slug``, a Python regular expression; the dashboard's
  form checks the same rule before sending).

The server is their single source: the pages draw with these values instead of copies of
their own.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Response
from pydantic import BaseModel, Field

from server.api.methods import AllowAllMethodsRoute
from server.presentation import PALETTE
from server.schemas import StudyCreate

#: The slug rule of a new study, read from the body model that enforces it.
SLUG_PATTERN: str = StudyCreate.model_json_schema()["properties"]["slug"]["pattern"]

router = APIRouter(prefix="/api", tags=["constants"], route_class=AllowAllMethodsRoute)


class ConstantsPublic(BaseModel):
    """Presentation constants shared by the server's views and the pages."""

    palette: list[Annotated[list[Annotated[int, Field(ge=0, le=255)]],
                            Field(min_length=3, max_length=3)]] = Field(
        description="agent colours, (r, g, b) with 0-255 channels; agent i is palette[i % len(palette)]")
    slug_pattern: str = Field(description="the regular expression a new study's slug must match "
                                          "(POST /api/admin/studies)")


@router.get("/constants", response_model=ConstantsPublic)
def read_constants(response: Response) -> ConstantsPublic:
    """The agent palette (the same one the 3D views draw with) and the slug rule."""
    response.headers["Cache-Control"] = "no-cache"
    return ConstantsPublic(palette=[list(c) for c in PALETTE], slug_pattern=SLUG_PATTERN)
