"""The constants the browser pages share with the server (public, no data):

- ``GET /api/constants`` — ``{"palette": [[r, g, b], ...]}``, the agent colours of
  :data:`server.presentation.PALETTE` (0-255 channels; agent ``i`` gets ``palette[i % len]``).

The server is their single source: the pages draw with these values instead of copies of
their own.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Response
from pydantic import BaseModel, Field

from server.api.methods import AllowAllMethodsRoute
from server.presentation import PALETTE

router = APIRouter(prefix="/api", tags=["constants"], route_class=AllowAllMethodsRoute)


class ConstantsPublic(BaseModel):
    """Presentation constants shared by the server's views and the pages."""

    palette: list[Annotated[list[Annotated[int, Field(ge=0, le=255)]],
                            Field(min_length=3, max_length=3)]] = Field(
        description="agent colours, (r, g, b) with 0-255 channels; agent i is palette[i % len(palette)]")


@router.get("/constants", response_model=ConstantsPublic)
def read_constants(response: Response) -> ConstantsPublic:
    """The agent palette (the same one the 3D views draw with)."""
    response.headers["Cache-Control"] = "no-cache"
    return ConstantsPublic(palette=[list(c) for c in PALETTE])
