"""Shared presentation constants: the server is their single source (server/presentation.py),
serves the palette to the pages (GET /api/constants, public), and the pages share one set of
modules under static/common/ (served under /static/common/, nothing loaded from the network)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from server.presentation import PALETTE, agent_colour, generator_text, word_text

STATIC = Path(__file__).resolve().parents[2] / "static"
COMMON = ("http.js", "dom.js", "format.js")


def test_the_palette_is_served_to_anyone(client: Any) -> None:
    response = client.get("/api/constants")  # no login, no token
    assert response.status_code == 200, response.text
    palette = response.json()["palette"]
    assert palette == [list(c) for c in PALETTE]
    assert len(palette) == len(set(map(tuple, palette))) >= 2
    for colour in palette:
        assert len(colour) == 3 and all(isinstance(v, int) and 0 <= v <= 255 for v in colour)


def test_agent_colours_cycle_through_the_palette() -> None:
    assert agent_colour(0) == PALETTE[0]
    assert agent_colour(len(PALETTE) + 1) == PALETTE[1]


@pytest.mark.parametrize(("word", "text"), [
    ((), "e"),
    ((1,), "σ₁"),
    ((1, -2), "σ₁ σ₂⁻¹"),
    ((-12, 3), "σ₁₂⁻¹ σ₃"),
])
def test_braid_words_as_text(word: tuple[int, ...], text: str) -> None:
    assert word_text(word) == text


def test_a_long_word_shows_its_end() -> None:
    word = tuple(range(1, 6))
    assert word_text(word, limit=2) == "… σ₄ σ₅"
    assert generator_text(-7) == "σ₇⁻¹"


@pytest.mark.parametrize("name", COMMON)
def test_the_common_modules_are_served(client: Any, name: str) -> None:
    response = client.get(f"/static/common/{name}")
    assert response.status_code == 200
    assert "javascript" in response.headers["content-type"]
    assert "export " in response.text


def _modules() -> list[Path]:
    return sorted(STATIC.rglob("*.js"))


def test_every_page_import_is_local_and_resolves() -> None:
    """ES-module imports of the pages are relative paths to files that exist (no bare names, no
    URLs: nothing comes from the network)."""
    seen = 0
    for path in _modules():
        for spec in re.findall(r"""^\s*import\s[^;]*?from\s+["']([^"']+)["']""", path.read_text(), re.M):
            seen += 1
            assert spec.startswith(("./", "../")), f"{path}: import {spec!r} is not a relative path"
            assert (path.parent / spec).resolve().is_file(), f"{path}: {spec!r} does not exist"
    assert seen >= 8
    for page in ("dashboard", "participant", "sandbox"):
        html = (STATIC / page / "index.html").read_text()
        assert not re.search(r"""(src|href)=["'](https?:)?//""", html), f"{page} loads from the network"


def test_the_pages_hold_no_palette_or_http_helper_of_their_own() -> None:
    r, g, b = PALETTE[0]
    triple = re.compile(rf"\[\s*{r}\s*,\s*{g}\s*,\s*{b}\s*\]")
    for path in _modules():
        text = path.read_text()
        assert not triple.search(text), f"{path} has a copy of the palette"
        if path.parent.name != "common":
            assert "X-CSRF-Token" not in text and "class ApiError" not in text, path
            assert "document.getElementById(id)" not in text, path
