"""Every page's own files load (issue 21, item 6: the favicon was a 404 in every console)."""

from __future__ import annotations

from typing import Any

import pytest


@pytest.mark.parametrize("path", ["/study/demo", "/dashboard", "/sandbox"])
def test_a_page_asks_for_nothing_the_server_lacks(page: Any, live_server: Any, path: str) -> None:
    # what a browser without a link asks for (headed Chromium does): a 404 before
    response = page.request.get(f"{live_server.url}/favicon.ico")
    assert response.ok and response.headers["content-type"].startswith("image/svg+xml")
    failed: list[str] = []
    page.on("response", lambda r: failed.append(f"{r.status} {r.url}")
            if r.status >= 400 and "/api/" not in r.url else None)  # an API 401 is an answer
    icons: list[str] = []
    page.on("request", lambda r: icons.append(r.url) if "favicon" in r.url else None)
    page.goto(f"{live_server.url}{path}")
    page.wait_for_load_state("networkidle")
    assert icons, "the page links no icon"
    assert not failed, failed
