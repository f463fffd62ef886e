"""The sandbox's view tabs (issue 21, item 5): each tab shows only its panes, and "2D + 3D"
gives the 3D view a frame large enough to use at 1280 x 720."""

from __future__ import annotations

from typing import Any

import pytest

from tests.browser.conftest import sized_page
from tests.browser.test_sandbox import _close_sessions, wait_for_js  # noqa: F401

VIEWPORT = {"width": 1280, "height": 720}
#: The 3D frame at "2D + 3D" must at least be this large (px): viser's own panel (its
#: "small" width, folded) then leaves most of the braid in view.
MIN_3D = {"width": 400, "height": 300}


@pytest.fixture
def small(browser: Any) -> Any:
    with sized_page(browser, VIEWPORT) as page:
        yield page


def _box(page: Any, selector: str) -> Any:
    return page.locator(selector).bounding_box()


@pytest.mark.parametrize(("mode", "shown", "hidden"), [
    ("2d", ["#pane-2d"], ["#braid3d"]), ("3d", ["#braid3d"], ["#pane-2d"]),
    ("split", ["#pane-2d", "#braid3d"], [])])
def test_a_tab_shows_only_its_panes(live_server: Any, small: Any, screenshots_dir: Any,
                                    mode: str, shown: list[str], hidden: list[str]) -> None:
    small.goto(f"{live_server.url}/sandbox")
    small.wait_for_selector("#agents-body tr")
    small.click(f".tab[data-mode='{mode}']")
    assert small.get_attribute(f".tab[data-mode='{mode}']", "aria-pressed") == "true"
    for selector in hidden:
        assert _box(small, selector) is None, (mode, selector, _box(small, selector))
    for selector in shown:
        box = _box(small, selector)
        assert box and box["y"] + box["height"] <= VIEWPORT["height"] + 1, (mode, selector, box)
    small.screenshot(path=str(screenshots_dir / f"sandbox-views-{mode}-1280x720.png"))
    if mode == "split":
        frame = _box(small, "#viser-frame")
        assert frame["width"] >= MIN_3D["width"] and frame["height"] >= MIN_3D["height"], frame
        assert _box(small, "#topview")["width"] >= 200
    if mode == "2d":  # the top view takes the room the 3D pane left
        assert _box(small, "#topview")["width"] >= 380
    wait_for_js(small, "document.getElementById('viser-frame').src !== ''")
    assert not small.js_errors, small.js_errors
