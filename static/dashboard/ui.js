// What every dashboard view shares: the banner (flash), errors shown as sentences, durations,
// the reason / confirm dialog, copy buttons.

import { $, node } from "../common/dom.js";
import { ApiError } from "../common/http.js";
import { sentence } from "./errors.js";

let onLoggedOut = () => {};

/** What to do when an answer says the login is gone (the app shows the login form). */
export function setLoggedOutHandler(fn) { onLoggedOut = fn; }

/** Show `text` in the banner (an error stays until cleared or replaced; a note fades). */
export function flash(text, isError = false) {
  const f = $("flash");
  f.textContent = text;
  f.className = isError ? "flash error" : "flash";
  f.setAttribute("role", isError ? "alert" : "status");
  f.hidden = !text;
  if (text && !isError) setTimeout(() => { if (f.textContent === text) f.hidden = true; }, 5000);
}

/** Clear the banner (an action that succeeded after an error). */
export function clearFlash() { flash(""); }

/** Show an error as a sentence, in `where` (an element) or the banner; 401 goes to login. */
export function showError(error, where) {
  if (error instanceof ApiError && error.status === 401) { onLoggedOut(); return; }
  const text = sentence(error);
  if (where) { where.textContent = text; where.hidden = false; } else flash(text, true);
}

/** Seconds as "42 s" or "3 min 05 s" ("–" when unknown). */
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  if (seconds < 90) return `${seconds.toFixed(0)} s`;
  const m = Math.floor(seconds / 60), s = Math.round(seconds % 60);
  return `${m} min ${String(s).padStart(2, "0")} s`;
}

/** An ISO time as the browser's local date and time ("–" when absent). */
export function when(iso) { return iso ? new Date(iso).toLocaleString() : "–"; }

/** A fraction 0..1 as "87%" ("–" when unknown). */
export function percent(x, digits = 0) {
  return x === null || x === undefined || !Number.isFinite(x) ? "–" : `${(x * 100).toFixed(digits)}%`;
}

/** A read-only field with a Copy button (the Prolific URL, the pilot link). */
export function copyField(id, value, label) {
  const input = node("input", { id, value, readonly: true, class: "copy-value", "aria-label": label });
  const button = node("button", { type: "button", class: "copy", onclick: async () => {
    input.select();
    try { await navigator.clipboard.writeText(input.value); } catch { document.execCommand("copy"); }
    button.textContent = "Copied";
    setTimeout(() => { button.textContent = "Copy"; }, 1500);
  } }, "Copy");
  return node("div", { class: "copy-row" }, input, button);
}

/**
 * Ask for a reason (or only a confirmation) in the page's <dialog id="ask">. Resolves to the
 * reason text ("" without a reason field), or null when cancelled.
 */
export function ask({ title, text, reason = true, confirmLabel = "OK", danger = false }) {
  const dialog = $("ask");
  $("ask-title").textContent = title;
  $("ask-text").textContent = text || "";
  const field = $("ask-reason");
  field.value = "";
  $("ask-reason-label").hidden = !reason;
  field.required = reason;
  const ok = $("ask-ok");
  ok.textContent = confirmLabel;
  ok.className = danger ? "danger" : "primary";
  return new Promise((resolve) => {
    const done = (value) => { dialog.close(); $("ask-form").onsubmit = null; $("ask-cancel").onclick = null; resolve(value); };
    $("ask-form").onsubmit = (event) => { event.preventDefault(); done(reason ? field.value.trim() : ""); };
    $("ask-cancel").onclick = () => done(null);
    dialog.oncancel = () => done(null);
    dialog.showModal();
    (reason ? field : ok).focus();
  });
}
