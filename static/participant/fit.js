// The window check: the video and both answer buttons must be visible together, without
// scrolling, before a trial starts (the trial screen's own layout is measured, so what is
// checked is what the participant will see). When they do not fit, the page asks to enlarge the
// window (or zoom out), to turn a phone, or offers full screen, and re-checks on every resize.

import { $ } from "../common/dom.js";

/** The smallest video side (CSS pixels) at which the agents are still easy to tell apart. */
export const MIN_VIDEO_PX = 280;

/**
 * Measure the trial screen as it would be laid out now (shown for the measurement only, in the
 * same task, so nothing is painted). Resolves to `{fits, videoPx, window: {w, h}, dpr, why}`.
 */
export function measure() {
  const screens = [...document.querySelectorAll(".screen")];
  const shown = screens.filter((s) => !s.hidden);
  const trial = $("screen-trial");
  const scroll = [window.scrollX, window.scrollY];
  for (const s of shown) s.hidden = true;
  trial.hidden = false;
  window.scrollTo(0, 0);
  const box = $("video-box").getBoundingClientRect();
  const row = trial.querySelector(".answer-row").getBoundingClientRect();
  trial.hidden = true;
  for (const s of shown) s.hidden = false;
  window.scrollTo(...scroll);
  const w = window.innerWidth;
  const h = window.innerHeight;
  const videoPx = Math.floor(Math.min(box.width, box.height));
  let why = null;
  if (videoPx < MIN_VIDEO_PX) why = "small";
  else if (row.bottom > h + 0.5 || box.top < -0.5) why = "buttons";
  else if (box.right > w + 0.5 || row.right > w + 0.5) why = "narrow";
  return { fits: why === null, videoPx, window: { w, h }, dpr: window.devicePixelRatio || 1, why };
}

function advice(result) {
  const { w, h } = result.window;
  const touch = window.matchMedia && window.matchMedia("(pointer: coarse)").matches;
  if (touch && w > h) return "Please turn your phone or tablet upright (portrait): in landscape the video would be too small.";
  if (touch) return "Please close other panels or zoom out so that the video and the buttons fit on the screen.";
  return "Please make the browser window larger (or maximise it), zoom out with Ctrl and − (⌘ and − on a Mac), or use full screen.";
}

export function fullscreenAvailable() {
  return Boolean(document.fullscreenEnabled && document.documentElement.requestFullscreen);
}

/** Toggle full screen (an optional comfort; the check does not require it). */
export async function toggleFullscreen() {
  try {
    if (document.fullscreenElement) await document.exitFullscreen();
    else await document.documentElement.requestFullscreen({ navigationUI: "hide" });
  } catch (error) {
    console.warn("full screen refused", error);
  }
}

/**
 * Resolve once the trial layout fits (at once when it already does). Otherwise show the check
 * screen (through `show`), re-measure on resize and orientation change, and resolve when the
 * participant continues after it fits. `report(result)` is called with the first measurement
 * and with the one that finally fits.
 */
export function ensureFits(show, report = () => {}) {
  const first = measure();
  report(first);
  if (first.fits) return Promise.resolve(first);
  const previous = document.body.dataset.screen;
  return new Promise((resolve) => {
    const button = $("check-continue");
    const update = () => {
      const result = measure();
      $("check-advice").textContent = result.fits
        ? "Thank you: the video and the buttons now fit. Press Continue."
        : advice(result);
      $("check-size").textContent = `Window: ${result.window.w} × ${result.window.h} px; ` +
        `the video would be ${result.videoPx} px wide (at least ${MIN_VIDEO_PX} needed)` +
        (result.why === "buttons" ? " and the buttons would be below the bottom edge." : ".");
      button.disabled = !result.fits;
      return result;
    };
    const done = () => {
      const result = update();
      if (!result.fits) return;
      window.removeEventListener("resize", update);
      window.removeEventListener("orientationchange", update);
      button.removeEventListener("click", done);
      report(result);
      if (previous) show(previous);
      resolve(result);
    };
    window.addEventListener("resize", update);
    window.addEventListener("orientationchange", update);
    button.addEventListener("click", done);
    $("check-fullscreen").hidden = !fullscreenAvailable();
    show("check");
    update();
  });
}
