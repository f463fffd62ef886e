"""How every view of the app draws the same things: the agent palette and braid words as text.

The single source of these shared presentation constants. The Python views (the viser bridge of
the live sandbox) import them from here; the browser pages get the palette from
``GET /api/constants`` (:mod:`server.api.routes.constants`), and the braid-word text from the one
JavaScript formatter, ``static/common/format.js`` (same notation as :func:`word_text`).
"""

from __future__ import annotations

from typing import Iterable

#: Agent colours, ``(r, g, b)`` with 0-255 channels; agent ``i`` is drawn in
#: ``PALETTE[i % len(PALETTE)]`` (:func:`agent_colour`).
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (214, 39, 40), (44, 160, 44), (255, 127, 14), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (23, 190, 207), (188, 189, 34), (127, 127, 127), (0, 0, 128), (128, 0, 0),
)


def agent_colour(i: int) -> tuple[int, int, int]:
    """The colour of agent ``i`` (index from 0), ``(r, g, b)`` with 0-255 channels."""
    return PALETTE[i % len(PALETTE)]


_SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def generator_text(g: int) -> str:
    """One braid generator as text: ``+i`` -> ``σᵢ``, ``-i`` -> ``σᵢ⁻¹`` (``g`` nonzero)."""
    return f"σ{str(abs(g)).translate(_SUBSCRIPTS)}{'⁻¹' if g < 0 else ''}"


def word_text(word: Iterable[int], limit: int = 40) -> str:
    """A braid word (signed generators, ``+i`` = σᵢ, ``-i`` = σᵢ⁻¹) as text, generators separated
    by spaces: ``e`` when empty; a word longer than ``limit`` shows its last ``limit`` generators
    after ``…``."""
    parts = [generator_text(g) for g in word]
    if not parts:
        return "e"
    return " ".join(parts if len(parts) <= limit else ["…", *parts[-limit:]])
