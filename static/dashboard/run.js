// A study's run page: the links (participant, Prolific with its placeholders, pilot), the
// participant preview, the completion code and URL, the order of the videos, the attention
// checks and the withdrawal policy.

import { $, node } from "../common/dom.js";
import { api } from "../common/http.js";
import { clearFlash, copyField, flash, showError } from "./ui.js";

let base = null;

function fill(settings) {
  const completion = $("completion-form").elements;
  completion.completion_code.value = settings.completion_code ?? "";
  completion.redirect_url.value = settings.redirect_url ?? "";
  const order = $("order-form").elements;
  order.counterbalancing.value = settings.counterbalancing || "shuffle";
  order.subset_count.value = settings.subset_count ?? "";
  order.subset_count.disabled = order.counterbalancing.value !== "subsets";
  order.withdrawal_policy.value = settings.withdrawal_policy || "delete";
  $("catch-form").elements.count.value = settings.catch_trials ?? 0;
  $("catch-status").textContent = `${settings.catch_trials ?? 0} attention check${settings.catch_trials === 1 ? "" : "s"} in the set, ${settings.trials ?? "–"} scored videos`;
}

$("order-form").elements.counterbalancing.addEventListener("change", (event) => {
  $("order-form").elements.subset_count.disabled = event.target.value !== "subsets";
});

/** PUT the settings `body`; say what happened in `status` (a new version on an open study). */
async function putSettings(body, status) {
  $("run-error").hidden = true;
  try {
    const settings = await api(`${base}/settings`, { method: "PUT", body });
    fill(settings);
    clearFlash();
    status.textContent = settings.new_version ? `saved: this made version ${settings.new_version}` : "saved";
  } catch (error) {
    status.textContent = "";
    showError(error, $("run-error"));
  }
}

$("completion-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const f = event.target.elements;
  putSettings({ completion_code: f.completion_code.value.trim(), redirect_url: f.redirect_url.value.trim() || null },
    $("completion-status"));
});

$("order-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const f = event.target.elements;
  const body = { counterbalancing: f.counterbalancing.value, withdrawal_policy: f.withdrawal_policy.value };
  if (body.counterbalancing === "subsets") body.subset_count = Number(f.subset_count.value);
  putSettings(body, $("order-status"));
});

$("catch-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const count = Number(event.target.elements.count.value);
  $("catch-status").textContent = "rendering the attention checks…";
  $("run-error").hidden = true;
  try {
    fill(await api(`${base}/catch-trials`, { method: "POST", body: { count } }));
    clearFlash();
  } catch (error) {
    $("catch-status").textContent = "";
    showError(error, $("run-error"));
  }
});

$("preview-button").addEventListener("click", async () => {
  // open the tab now (a popup blocker allows it during the click), point it at the link after
  const tab = window.open("about:blank", "_blank");
  try {
    const preview = await api(`${base}/preview`, { method: "POST" });
    clearFlash();
    const url = new URL(preview.url, location.href).href;
    if (tab) tab.location = url; else flash(`Preview link (valid 24 h): ${url}`);
  } catch (error) {
    if (tab) tab.close();
    showError(error, $("run-error"));
  }
});

/** A new pilot link (its key is made by the server; earlier links stay valid). */
async function makePilotLink() {
  try {
    const link = await api(`${base}/pilot-link`, { method: "POST" });
    $("link-pilot").value = new URL(link.url, location.href).href;
  } catch (error) {
    showError(error, $("run-error"));
  }
}

export async function renderRun(slug) {
  base = `/api/admin/studies/${encodeURIComponent(slug)}`;
  $("run-error").hidden = true;
  for (const id of ["completion-status", "order-status"]) $(id).textContent = "";
  const box = $("links-box");
  box.replaceChildren();
  try {
    const [links, settings] = await Promise.all([api(`${base}/links`), api(`${base}/settings`)]);
    box.append(
      node("label", {}, "Participant link", copyField("link-participant", links.participant_url, "participant link")),
      node("label", {}, "Prolific study URL (paste into Prolific: it fills in the placeholders)",
        copyField("link-prolific", links.prolific_url, "Prolific study URL")),
      node("label", {}, "Pilot link (participants marked pilot, never analysed)",
        copyField("link-pilot", "", "pilot link (press Make a pilot link)")),
      node("button", { id: "make-pilot-link", type: "button", onclick: makePilotLink }, "Make a pilot link"));
    fill(settings);
  } catch (error) {
    showError(error, $("run-error"));
  }
}
