// The researcher dashboard: login, the studies list (create / open / close, build progress)
// and a study's pages: analysis (thesis Fig 5.8, drawn as SVG, with exports), stimuli,
// participants, texts, run & links. Each page is a module; this one routes.
//
// Routes (location.hash): #/studies, #/studies/{slug}/{analysis|stimuli|participants|texts|run|
// screening|recruitment} (?bots=1 on the analysis), #/accounts. A viewer's pages hide what
// changes something (accounts.js: applyRole).

import { $, node } from "../common/dom.js";
import { api, ApiError, setCsrf } from "../common/http.js";
import { loadResearcher, showResearcher, wireLoginForm } from "../common/login.js";
import { applyRole, renderAccounts } from "./accounts.js";
import { renderAnalysis } from "./analysis.js";
import { renderRecruitment } from "./recruitment.js";
import { renderParticipants } from "./participants.js";
import { renderRun } from "./run.js";
import { renderScreening } from "./screening.js";
import { renderStimuli } from "./stimuli.js";
import { discardTexts, renderTexts, unsavedTexts } from "./texts.js";
import { ask, clearFlash, duration, flash, setLoggedOutHandler, showError } from "./ui.js";

let me = null;
let pollTimer = null;

const PAGES = { analysis: renderAnalysis, stimuli: renderStimuli, participants: renderParticipants,
  texts: renderTexts, run: renderRun, screening: renderScreening,
  recruitment: renderRecruitment };

function showView(name) {
  for (const v of document.querySelectorAll(".view")) v.hidden = v.id !== `view-${name}`;
  $("study-head").hidden = !(name in PAGES);
  document.body.dataset.view = name;
}

function loggedOut() {
  me = null;
  applyRole(null);
  showResearcher(null);
  setCsrf(null);
  showView("login");
}
setLoggedOutHandler(loggedOut);

// ---------------------------------------------------------------- auth

async function loadMe() {
  me = await loadResearcher();
  applyRole(me);
  return me;
}

wireLoginForm((researcher) => {
  me = researcher;
  applyRole(me);
  clearFlash();
  if (!location.hash || location.hash === "#/login") location.hash = "#/studies";
  else route();
}, {
  errorMessage: (error) => (error instanceof ApiError && error.status === 429
    ? "Too many failed attempts; wait a few minutes." : "Wrong username or password."),
});

$("logout").addEventListener("click", async () => {
  try { await api("/api/auth/logout", { method: "POST" }); } catch { /* already logged out */ }
  loggedOut();
  location.hash = "#/login";
});

// ---------------------------------------------------------------- the slug rule (the server's)

/**
 * The server's slug rule (a Python regular expression, GET /api/constants) as an HTML
 * `pattern`: Chromium compiles `pattern` with the `v` flag, in which a `-` inside a class must
 * be escaped; the anchors are implied. Returns null when it cannot be compiled (the server
 * still checks).
 */
export function htmlPattern(serverPattern) {
  const inner = serverPattern.replace(/^\^/, "").replace(/\$$/, "")
    .replace(/\[([^\]]*)\]/g, (_, body) => `[${body.replace(/(^|[^\\])-(?=\]|$)/g, "$1\\-")}]`);
  try {
    new RegExp(`^(?:${inner})$`, "v");
    return inner;
  } catch {
    return null;
  }
}

async function loadSlugRule() {
  try {
    const constants = await api("/api/constants");
    const pattern = constants.slug_pattern && htmlPattern(constants.slug_pattern);
    if (pattern) $("create-slug").pattern = pattern;
  } catch { /* the server checks the slug anyway */ }
}

// ---------------------------------------------------------------- studies

let studiesRequest = 0;

/** Where a build stands, saying what is counted. */
export function creationText(creation) {
  if (!creation) return "creating";
  const { stage, done = 0, total = 0 } = creation;
  if (stage === "designing") return `designing: ${done} of at most ${total} candidate episodes simulated`;
  if (stage === "rendering") return `rendering videos: ${done} of ${total} done`;
  if (stage === "checks") return `rendering ${total} attention check${total === 1 ? "" : "s"}`;
  if (stage === "saving") return "saving the study";
  return "waiting for another build";
}

async function renderStudies() {
  showView("studies");
  const body = $("studies-body");
  const mine = ++studiesRequest;   // a slower, older answer must not overwrite a newer one
  let studies;
  try {
    studies = await api("/api/admin/studies");
  } catch (error) {
    return showError(error);
  }
  if (mine !== studiesRequest) return;
  if (!Array.isArray(studies)) studies = studies.studies || [];
  $("studies-empty").hidden = studies.length > 0;
  body.replaceChildren(...studies.map(studyRow));
  clearTimeout(pollTimer);
  const building = studies.some((s) => s.status === "creating");
  if (!building) $("create-status").textContent = "";
  if (building) {
    // A study being created: poll its status until its stimuli are rendered.
    pollTimer = setTimeout(() => { if (document.body.dataset.view === "studies") renderStudies(); }, 1500);
  }
}

function studyRow(study) {
  const p = study.progress || {};
  const slug = study.slug;
  const ready = study.status === "open" || study.status === "closed";
  const action = study.status === "open" ? "close" : "open";
  const c = study.creation;
  const statusText = study.status === "creating" ? creationText(c) : study.status;
  const page = (name) => `#/studies/${encodeURIComponent(slug)}/${name}`;
  const progressBar = study.status === "creating" && c && c.stage === "rendering" && c.total
    ? node("progress", { max: c.total, value: c.done, class: "build-progress" }) : null;
  return node("tr", { dataset: { slug } },
    node("td", {}, node("div", {}, ready ? node("a", { href: page("analysis") }, study.title) : study.title),
      node("div", { class: "slug" }, slug)),
    node("td", {}, node("span", { class: `status ${study.status}`, title: study.error || (c && c.message) || "" }, statusText),
      progressBar, study.status === "failed" && study.error ? node("div", { class: "error small" }, study.error) : null),
    node("td", { class: "num" }, study.stimulus_count ?? study.trial_count ?? "–"),
    node("td", { class: "num" }, p.started ?? "–"),
    node("td", { class: "num" }, p.completed ?? "–"),
    node("td", { class: "num" }, p.declined ?? "–"),
    node("td", { class: "num" }, duration(p.median_duration_s)),
    node("td", { class: "actions" },
      ready ? node("button", { class: `study-${action}`, onclick: () => setStatus(slug, action) },
        action === "open" ? "Open" : "Close") : null,
      ready ? node("a", { class: "button", href: page("analysis") }, "Analysis") : null,
      ready ? node("a", { class: "button", href: `/study/${encodeURIComponent(slug)}`, target: "_blank", rel: "noopener" }, "Participant link") : null,
    ));
}

/** A study whose texts still have placeholders opens only once the researcher confirms it
 * (the server answers 409 until then): participants would read "[FILL IN: ...]".
 * Resolves to whether it was opened. */
async function openConfirmingPlaceholders(path, slug) {
  try {
    await api(path, { method: "POST" });
    return true;
  } catch (error) {
    if (!(error instanceof ApiError && error.status === 409 && /placeholder/i.test(error.detail))) throw error;
    const answer = await ask({ title: "Open with placeholders left?", text: error.detail, reason: false,
      confirmLabel: "Open anyway", danger: true });
    if (answer === null) { flash(`Study ${slug} stays closed.`); return false; }
    await api(`${path}?confirm_placeholders=true`, { method: "POST" });
    return true;
  }
}

async function setStatus(slug, action) {
  const path = `/api/admin/studies/${encodeURIComponent(slug)}/${action}`;
  try {
    if (action === "open" && !(await openConfirmingPlaceholders(path, slug))) return;
    if (action !== "open") await api(path, { method: "POST" });
    flash(`Study ${slug} is ${action === "open" ? "open" : "closed"}.`);
    renderStudies();
  } catch (error) {
    showError(error);
  }
}

$("create-counterbalancing").addEventListener("change", (event) => {
  $("create-subsets-label").hidden = event.target.value !== "subsets";
});

$("create-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const formEl = event.target;
  const error = $("create-error");
  error.hidden = true;
  const slug = $("create-slug");
  if (!formEl.checkValidity()) {
    // the browser's own checks (the slug's pattern is the server's rule), as sentences
    const bad = [...formEl.elements].filter((e) => e.willValidate && !e.validity.valid);
    error.textContent = bad.map((e) => {
      const label = e.closest("label")?.firstChild?.textContent.trim() || e.name;
      if (e === slug && e.validity.patternMismatch) {
        return `Slug must be lower-case letters, digits, '-' and '_' only, starting with a letter or digit, at most 64 characters (“${e.value}” is not).`;
      }
      if (e.validity.valueMissing) return `${label} is required.`;
      return `${label}: ${e.validationMessage}`;
    }).join(" ");
    error.hidden = false;
    bad[0]?.focus();
    return;
  }
  const form = new FormData(formEl);
  const body = {
    slug: form.get("slug").trim(),
    title: form.get("title").trim(),
    stimulus_count: Number(form.get("stimulus_count")),
    stimulus_seed: Number(form.get("stimulus_seed")),
    completion_code: form.get("completion_code").trim(),
    counterbalancing: form.get("counterbalancing"),
    catch_trials: Number(form.get("catch_trials") || 0),
    balance_planners: form.get("balance_planners") === "on",
  };
  if (body.counterbalancing === "subsets") body.subset_count = Number(form.get("subset_count"));
  const redirect = String(form.get("redirect_url") || "").trim();
  if (redirect) body.redirect_url = redirect;
  $("create-status").textContent = "Sending…";
  try {
    const study = await api("/api/admin/studies", { method: "POST", body });
    $("create-status").textContent = study.status === "creating"
      ? "Designing and rendering the videos in the background; the table shows how far." : "Created.";
    clearFlash();
    formEl.reset();
    $("create-subsets-label").hidden = true;
    renderStudies();
  } catch (err) {
    $("create-status").textContent = "";
    showError(err, error);
  }
});

// ---------------------------------------------------------------- a study's pages

let headRequest = 0;

/** The study's heading and tabs (title, status, the page in view). */
async function renderHead(slug, pageName) {
  const mine = ++headRequest;
  $("study-slug").textContent = slug;
  for (const a of $("study-tabs").querySelectorAll("a")) {
    a.href = `#/studies/${encodeURIComponent(slug)}/${a.dataset.page}`;
    a.classList.toggle("active", a.dataset.page === pageName);
    if (a.dataset.page === pageName) a.setAttribute("aria-current", "page"); else a.removeAttribute("aria-current");
  }
  try {
    const study = await api(`/api/admin/studies/${encodeURIComponent(slug)}`);
    if (mine !== headRequest) return null;
    $("study-title").textContent = study.title;
    const status = $("study-status");
    status.textContent = study.status;
    status.className = `status ${study.status}`;
    return study;
  } catch (error) {
    if (mine === headRequest) showError(error);
    return null;
  }
}

// ---------------------------------------------------------------- routing

async function route() {
  clearTimeout(pollTimer);
  if (!me) { showView("login"); $("login-username").focus(); return; }
  const [path, queryString] = (location.hash.replace(/^#/, "") || "/studies").split("?");
  const query = new URLSearchParams(queryString || "");
  if (path === "/accounts") { showView("accounts"); return renderAccounts(); }
  const m = path.match(/^\/studies\/([^/]+)\/([a-z]+)$/);
  if (m && m[2] in PAGES) {
    const slug = decodeURIComponent(m[1]);
    showView(m[2]);
    const study = renderHead(slug, m[2]);
    return PAGES[m[2]](slug, { query, study });
  }
  return renderStudies();
}

/** Whether going from `oldURL` to `newURL` leaves a study's texts page. */
function leavesTexts(oldURL, newURL) {
  const hash = (url) => new URL(url).hash.split("?")[0];
  return /\/texts$/.test(hash(oldURL)) && hash(oldURL) !== hash(newURL);
}

window.addEventListener("hashchange", async (event) => {
  const unsaved = leavesTexts(event.oldURL, event.newURL) ? unsavedTexts() : [];
  if (!unsaved.length) return route();
  // Stay on the texts page (no hashchange: nothing re-renders) until the researcher decides.
  history.replaceState(null, "", event.oldURL);
  const names = `${unsaved.join(", ")} text${unsaved.length === 1 ? "" : "s"}`;
  const leave = await ask({ title: "Leave without saving?", reason: false, danger: true,
    text: `Your edits of the ${names} are not saved: leaving this page loses them.`,
    confirmLabel: "Leave and lose the edits" });
  if (leave === null) return;
  discardTexts();
  history.pushState(null, "", event.newURL);
  route();
});
loadSlugRule();
loadMe().then(route).catch((error) => showError(error));
