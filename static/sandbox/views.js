// The centre card's view tabs: the 2D top view, the 3D braid, or both. A tab shows only its
// panes (the other is display: none; the iframe stays in the DOM, so viser is not reloaded).
// "2D + 3D" in a centre column narrower than SPLIT_MIN_PX also moves the analysis below the
// views (the layout's `views-wide`, style.css), so the 3D frame is large enough to use
// beside viser's own panel.

import { $ } from "../common/dom.js";

/** Below this width of the centre card, the 2D and 3D views are tabs rather than side by side;
 * style.css's media query for `.layout.views-split` uses the window width it takes. */
export const SPLIT_MIN_PX = 760;

/** Wire the tabs to `view` (the TopView); returns setViewMode(mode), mode "2d" | "3d" | "split". */
export function setUpViews(state, view) {
  const card = $("view"), pane = $("pane-2d"), canvas = $("topview");

  /** The top view's canvas: the largest square its pane holds, at the screen's pixel density. */
  function fitCanvas() {
    if (pane.clientWidth === 0) return;  // hidden (the 3D tab)
    const side = Math.max(200, Math.floor(Math.min(pane.clientWidth, pane.clientHeight)));
    canvas.style.width = `${side}px`;
    canvas.style.height = `${side}px`;
    const pixels = Math.round(side * Math.min(2, window.devicePixelRatio || 1));
    if (canvas.width !== pixels) { canvas.width = pixels; canvas.height = pixels; view.draw(); }
  }

  function setViewMode(mode) {
    state.viewMode = mode;
    card.classList.remove("mode-2d", "mode-3d", "mode-split");
    card.classList.add(`mode-${mode}`);
    card.closest(".layout").classList.toggle("views-split", mode === "split");
    for (const tab of document.querySelectorAll(".tabs .tab")) tab.setAttribute("aria-pressed", String(tab.dataset.mode === mode));
    fitCanvas();
  }

  for (const tab of document.querySelectorAll(".tabs .tab")) tab.addEventListener("click", () => setViewMode(tab.dataset.mode));
  new ResizeObserver(fitCanvas).observe(pane);
  return setViewMode;
}
