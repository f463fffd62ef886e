// The researcher dashboard: login, the studies list (create / open / close, progress) and the
// analysis page of a study (thesis Fig 5.8, drawn as SVG), with exports.
//
// Routes (location.hash): #/studies, #/studies/{slug}/analysis[?bots=1]

import { $, node } from "../common/dom.js";
import { api, ApiError, errorText, setCsrf } from "../common/http.js";
import { plot, fmt, fmtP } from "./plots.js";

let me = null;
let pollTimer = null;

const BLUE = "#2458c6", GREEN = "#1f9d55", RED = "#c8312b", GREY = "#6b7280";

function showView(name) {
  for (const v of document.querySelectorAll(".view")) v.hidden = v.id !== `view-${name}`;
  document.body.dataset.view = name;
}

function flash(text, isError = false) {
  const f = $("flash");
  f.textContent = text;
  f.className = isError ? "flash error" : "flash";
  f.hidden = !text;
  if (text && !isError) setTimeout(() => { if (f.textContent === text) f.hidden = true; }, 4000);
}

function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  if (seconds < 90) return `${seconds.toFixed(0)} s`;
  const m = Math.floor(seconds / 60), s = Math.round(seconds % 60);
  return `${m} min ${String(s).padStart(2, "0")} s`;
}

// ---------------------------------------------------------------- auth

async function loadMe() {
  try {
    me = await api("/api/auth/me");
    setCsrf(me.csrf_token);
  } catch (error) {
    if (!(error instanceof ApiError) || error.status !== 401) throw error;
    me = null;
    setCsrf(null);
  }
  $("who").hidden = !me;
  if (me) $("who-name").textContent = me.username;
  return me;
}

$("login-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const err = $("login-error");
  err.hidden = true;
  const body = { username: $("login-username").value, password: $("login-password").value };
  try {
    me = await api("/api/auth/login", { method: "POST", body });
    setCsrf(me.csrf_token);
    $("login-password").value = "";
    $("who").hidden = false;
    $("who-name").textContent = me.username;
    if (!location.hash || location.hash === "#/login") location.hash = "#/studies";
    else route();
  } catch (error) {
    err.textContent = error instanceof ApiError && error.status === 429
      ? "Too many failed attempts; wait a few minutes." : "Wrong username or password.";
    err.hidden = false;
  }
});

$("logout").addEventListener("click", async () => {
  try { await api("/api/auth/logout", { method: "POST" }); } catch { /* already logged out */ }
  me = null;
  setCsrf(null);
  $("who").hidden = true;
  location.hash = "#/login";
  route();
});

// ---------------------------------------------------------------- studies

let studiesRequest = 0;

async function renderStudies() {
  showView("studies");
  const body = $("studies-body");
  const mine = ++studiesRequest;   // a slower, older answer must not overwrite a newer one
  let studies;
  try {
    studies = await api("/api/admin/studies");
  } catch (error) {
    return handleError(error);
  }
  if (mine !== studiesRequest) return;
  if (!Array.isArray(studies)) studies = studies.studies || [];
  $("studies-empty").hidden = studies.length > 0;
  body.replaceChildren(...studies.map(studyRow));
  clearTimeout(pollTimer);
  if (!studies.some((s) => s.status === "creating")) $("create-status").textContent = "";
  if (studies.some((s) => s.status === "creating")) {
    // A study being created: poll its status until its stimuli are rendered.
    pollTimer = setTimeout(() => { if (document.body.dataset.view === "studies") renderStudies(); }, 1500);
  }
}

function studyRow(study) {
  const p = study.progress || {};
  const slug = study.slug;
  const ready = study.status === "open" || study.status === "closed";
  const action = study.status === "open" ? "close" : "open";
  const statusText = study.status === "creating" && study.creation
    ? `creating ${study.creation.done ?? 0}/${study.creation.total ?? "?"}` : study.status;
  return node("tr", { dataset: { slug } },
    node("td", {}, node("div", {}, study.title), node("div", { class: "slug" }, slug)),
    node("td", {}, node("span", { class: `status ${study.status}`, title: study.error || "" }, statusText)),
    node("td", { class: "num" }, study.stimulus_count ?? study.trial_count ?? "–"),
    node("td", { class: "num" }, p.started ?? "–"),
    node("td", { class: "num" }, p.completed ?? "–"),
    node("td", { class: "num" }, p.declined ?? "–"),
    node("td", { class: "num" }, duration(p.median_duration_s)),
    node("td", { class: "actions" },
      ready ? node("button", { class: `study-${action}`, onclick: () => setStatus(slug, action) },
        action === "open" ? "Open" : "Close") : null,
      ready ? node("a", { class: "button", href: `#/studies/${encodeURIComponent(slug)}/analysis` }, "Analysis") : null,
      ready ? node("a", { class: "button", href: `/study/${encodeURIComponent(slug)}`, target: "_blank", rel: "noopener" }, "Participant link") : null,
    ));
}

async function setStatus(slug, action) {
  try {
    await api(`/api/admin/studies/${encodeURIComponent(slug)}/${action}`, { method: "POST" });
    flash(`Study ${slug} is ${action === "open" ? "open" : "closed"}.`);
    renderStudies();
  } catch (error) {
    handleError(error);
  }
}

$("create-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const form = new FormData(event.target);
  const body = {
    slug: form.get("slug").trim(),
    title: form.get("title").trim(),
    stimulus_count: Number(form.get("stimulus_count")),
    stimulus_seed: Number(form.get("stimulus_seed")),
    completion_code: form.get("completion_code").trim(),
  };
  const redirect = String(form.get("redirect_url") || "").trim();
  if (redirect) body.redirect_url = redirect;
  $("create-status").textContent = "Creating…";
  try {
    const study = await api("/api/admin/studies", { method: "POST", body });
    $("create-status").textContent = study.status === "creating"
      ? "Designing and rendering the stimuli in the background…" : "Created.";
    event.target.reset();
    renderStudies();
  } catch (error) {
    $("create-status").textContent = "";
    handleError(error);
  }
});

// ---------------------------------------------------------------- analysis

let currentTab = "fits";
for (const tab of document.querySelectorAll(".tabs a")) {
  tab.addEventListener("click", (event) => {
    event.preventDefault();
    currentTab = tab.dataset.tab;
    for (const t of document.querySelectorAll(".tabs a")) t.classList.toggle("active", t === tab);
    for (const pane of document.querySelectorAll(".tab")) pane.hidden = pane.id !== `tab-${currentTab}`;
  });
}

$("include-bots").addEventListener("change", (event) => {
  const [path] = location.hash.split("?");
  location.hash = event.target.checked ? `${path}?bots=1` : path;
});

/** A fit of studies.legibility.analysis → {x, y, lower, upper} for plot(), or null. */
function fitLine(fit) {
  if (!fit || fit.status !== "ok" || !fit.band) return null;
  const { x, fit: y, lower, upper } = fit.band;
  if (!Array.isArray(x) || !Array.isArray(y)) return null;
  return { x, y, lower, upper };
}

function fitNotes(label, fit, reference) {
  if (!fit || fit.status !== "ok") return [`${label}: ${fit ? fit.message || fit.status : "no fit"}`];
  const notes = [`${label}: slope = ${fmt(fit.slope, 4)}, t = ${fmt(fit.t, 2)}, ${fmtP(fit.p)}`];
  const level = fit.band && fit.band.level ? Math.round(fit.band.level * 100) : 95;
  notes.push(`${fit.method} · intercept = ${fmt(fit.intercept, 4)} · n = ${fit.n} videos · ${level}% band of the mean`);
  if (reference) {
    const p = typeof reference.p === "number" ? fmtP(reference.p) : `p ${reference.p}`;
    notes.push(`thesis: slope = ${reference.slope}, t = ${reference.t}, ${p}`);
  }
  return notes;
}

let analysisRequest = 0;

async function renderAnalysis(slug, includeBots) {
  const mine = ++analysisRequest;
  showView("analysis");
  $("include-bots").checked = includeBots;
  $("analysis-title").textContent = `Analysis · ${slug}`;
  const base = `/api/admin/studies/${encodeURIComponent(slug)}`;
  const botsQuery = `?include_bots=${includeBots ? "true" : "false"}`;
  $("export-csv").href = `${base}/export.csv${botsQuery}`;
  $("export-json").href = `${base}/export.json${botsQuery}`;
  $("analysis-error").hidden = true;
  $("analysis-notes").hidden = true;
  $("analysis-summary").textContent = "Computing…";
  renderParticipantIssues(slug);
  for (const id of ["plot-correct-time", "plot-passing-time", "plot-error-rate", "mixed-model"]) $(id).replaceChildren();
  drawPlannerMix(base, mine);

  let a;
  try {
    a = await api(`${base}/analysis${botsQuery}`);
  } catch (error) {
    if (mine !== analysisRequest) return;
    $("analysis-summary").textContent = "";
    return handleError(error, $("analysis-error"));
  }
  if (mine === analysisRequest) drawAnalysis(a);
}

/** The study's planner mix: which planner made how many videos over which complexities (a
 * planner confounded with complexity shows here), and each video's planner variant. */
async function drawPlannerMix(base, mine) {
  const box = $("planner-mix");
  box.replaceChildren();
  let data;
  try { data = await api(`${base}/stimuli`); } catch { return; }
  if (mine !== analysisRequest) return;
  const trials = (data.stimuli || []).filter((s) => !s.practice)
    .sort((a, b) => a.complexity - b.complexity);
  if (!trials.length) return;
  const variant = (s) => {
    const params = (s.description && s.description.params) || {};
    const keys = Object.keys(params).sort();
    return keys.length ? `${s.planner}:${keys.map((k) => `${k}=${params[k]}`).join(",")}` : s.planner;
  };
  const mix = new Map();
  for (const s of trials) {
    const m = mix.get(s.planner) || { n: 0, lo: Infinity, hi: -Infinity };
    m.n += 1; m.lo = Math.min(m.lo, s.complexity); m.hi = Math.max(m.hi, s.complexity);
    mix.set(s.planner, m);
  }
  box.append(node("p", { class: "planner-mix-line" }, `Planner mix (${trials.length} videos): `
    + [...mix].map(([p, m]) => `${p} ${m.n} (complexity ${fmt(m.lo)}–${fmt(m.hi)})`).join(" · ")),
  node("details", {}, node("summary", {}, "Videos by complexity and planner"),
    node("table", { class: "coef planner-mix-table" },
      node("thead", {}, node("tr", {}, ...["video", "planner", "complexity", "duration"].map((h) => node("th", {}, h)))),
      node("tbody", {}, ...trials.map((s) => node("tr", {}, node("td", {}, s.key),
        node("td", {}, variant(s)), node("td", {}, fmt(s.complexity)), node("td", {}, duration(s.duration_s))))))));
}

/** Identity conflicts (with a release button each) and refused answers of a study. */
async function renderParticipantIssues(slug) {
  const base = `/api/admin/studies/${encodeURIComponent(slug)}`;
  let conflicts, refused;
  try {
    [conflicts, refused] = await Promise.all([api(`${base}/participants/conflicts`), api(`${base}/quarantine`)]);
  } catch (error) {
    return handleError(error);
  }
  const when = (iso) => (iso ? new Date(iso).toLocaleString() : "–");
  $("conflicts-empty").hidden = conflicts.length > 0;
  $("conflicts-body").replaceChildren(...conflicts.map((c) => node("tr", { dataset: { participant: c.participant_id } },
    node("td", {}, c.prolific_pid ?? "–"),
    node("td", { class: "num" }, c.conflicts),
    node("td", {}, when(c.last_conflict_at)),
    node("td", {}, c.completed ? "completed" : c.released_until ? `released until ${when(c.released_until)}` : "in progress"),
    node("td", { class: "actions" }, c.completed ? null : node("button", {
      class: "release",
      onclick: async () => {
        try {
          await api(`${base}/participants/${c.participant_id}/release`, { method: "POST" });
          flash(`Released ${c.prolific_pid}: their next visit continues their session.`);
        } catch (error) {
          handleError(error);
        }
        renderParticipantIssues(slug);
      },
    }, "Release")))));
  $("quarantine-empty").hidden = refused.length > 0;
  $("quarantine-body").replaceChildren(...refused.map((q) => node("tr", {},
    node("td", {}, q.prolific_pid ?? `#${q.participant_id}`),
    node("td", { class: "num" }, q.trial_index ?? "–"),
    node("td", { class: "num" }, q.status),
    node("td", { title: JSON.stringify(q.body) }, q.detail),
    node("td", {}, when(q.reported_at)))));
}

function drawAnalysis(a) {
  const ref = a.reference || {};
  $("analysis-summary").textContent = [
    `${a.n_rows ?? 0} responses`, `${a.n_participants ?? 0} participants`, `${a.n_stimuli ?? 0} videos`,
    a.include_bots ? "bots included" : "bots excluded",
  ].join(" · ");
  const messages = a.messages || [];
  const notes = $("analysis-notes");
  notes.hidden = messages.length === 0;
  notes.querySelector("summary").textContent = `${messages.length} note${messages.length === 1 ? "" : "s"} from the analysis`;
  notes.querySelector("ul").replaceChildren(...messages.map((m) => node("li", {}, m)));

  const per = a.stimuli || [];
  const label = (s) => `${s.stimulus_id}: complexity ${fmt(s.complexity)}, ${s.n_responses} answers`;
  plot($("plot-correct-time"), {
    title: "(a) Median time of a correct answer vs complexity",
    xLabel: "Complexity Index",
    yLabel: "median correct time / video length",
    series: [{ name: "videos (median correct time)", color: BLUE, marker: "cross",
      points: per.map((s) => ({ x: s.complexity, y: s.median_correct_time_norm, title: label(s) })) }],
    fits: [{ ...(fitLine(a.correct_time_fit) || {}), color: BLUE, name: "robust fit, 95% band" }],
    notes: fitNotes("Robust linear fit", a.correct_time_fit, ref.correct_time_fit),
  });
  plot($("plot-passing-time"), {
    title: "(b) Time of passing vs complexity",
    xLabel: "Complexity Index",
    yLabel: "passing time / video length",
    series: [{ name: "videos (red-blue passing)", color: GREEN, marker: "circle",
      points: per.map((s) => ({ x: s.complexity, y: s.passing_time_norm, title: label(s) })) }],
    fits: [{ ...(fitLine(a.passing_time_fit) || {}), color: GREEN, name: "robust fit, 95% band" }],
    notes: [...fitNotes("Robust linear fit", a.passing_time_fit, ref.passing_time_fit),
      ...(a.passing_time_fit && a.passing_time_fit.ols && Number.isFinite(a.passing_time_fit.ols.slope)
        ? [`OLS for comparison: slope = ${fmt(a.passing_time_fit.ols.slope, 4)}, t = ${fmt(a.passing_time_fit.ols.t, 2)}, ${fmtP(a.passing_time_fit.ols.p)}`]
        : [])],
  });
  const e = a.error_rate || {};
  const refE = ref.error_rate || {};
  plot($("plot-error-rate"), {
    title: "(c) Error rate vs complexity",
    xLabel: "Complexity Index",
    yLabel: "share of wrong answers",
    yDomain: [-0.04, 1.04],
    series: [{ name: "videos", color: RED, marker: "square",
      points: per.map((s) => ({ x: s.complexity, y: s.error_rate, title: label(s) })) }],
    notes: e.status === "ok" ? [
      `Pearson r = ${fmt(e.pearson_r, 3)} (r² = ${fmt(e.pearson_r2, 4)}), ${fmtP(e.pearson_p)}`,
      `Spearman ρ = ${fmt(e.spearman_rho, 3)}, ${fmtP(e.spearman_p)} · n = ${e.n} videos`,
      refE.pearson_r2 !== undefined ? `thesis: "r² = ${refE.pearson_r2}", p = ${refE.p}` : null,
    ].filter(Boolean) : [`Error rate: ${e.message || e.status || "not computed"}`],
  });
  drawMixed(a.mixed_model);
}

function drawMixed(m) {
  const box = $("mixed-model");
  box.replaceChildren(node("h2", {}, "(d) Mixed model: normalised time of correct answers"));
  if (!m) { box.append(node("p", { class: "muted" }, "No mixed model.")); return; }
  box.append(node("p", {}, node("code", {}, "response_s / duration_s ~ complexity + (1 | participant)"),
    " ", node("span", { class: "muted" }, m.method || "")));
  if (m.status !== "ok") box.append(node("p", { class: "muted" }, `${m.status}: ${m.message || ""}`));
  const pooled = m.pooled_ols_cluster;
  if (Number.isFinite(m.slope)) {
    box.append(node("table", { class: "coef" },
      node("thead", {}, node("tr", {}, ...["term", "estimate", "std. error", "z", "p"].map((h) => node("th", {}, h)))),
      node("tbody", {},
        node("tr", {}, node("td", {}, "intercept"), node("td", {}, fmt(m.intercept, 4)), node("td", {}, "–"), node("td", {}, "–"), node("td", {}, "–")),
        node("tr", { class: "slope" }, node("td", {}, "complexity (slope)"), node("td", {}, fmt(m.slope, 4)),
          node("td", {}, fmt(m.slope_se, 4)), node("td", {}, fmt(m.z, 2)), node("td", {}, fmtP(m.p))),
        ...(pooled && pooled.status === "ok" ? [node("tr", { class: "pooled" },
          node("td", {}, "slope, pooled OLS (participant-clustered SE)"), node("td", {}, fmt(pooled.slope, 4)),
          node("td", {}, fmt(pooled.slope_se, 4)), node("td", {}, fmt(pooled.z, 2)), node("td", {}, fmtP(pooled.p)))] : []))));
  }
  const facts = [["participants (groups)", m.n_groups], ["correct answers", m.n_obs],
    ["participant variance", fmt(m.group_variance, 5)], ["residual variance", fmt(m.residual_variance, 5)],
    ["converged", m.converged === undefined ? "–" : String(m.converged)]];
  if (m.status === "ok" && m.message) facts.push(["notes", m.message]);
  box.append(node("dl", { class: "kv" }, ...facts.flatMap(([k, v]) => [node("dt", {}, k), node("dd", {}, v ?? "–")])));
}

// ---------------------------------------------------------------- routing

function handleError(error, where) {
  if (error instanceof ApiError && error.status === 401) {
    me = null;
    $("who").hidden = true;
    showView("login");
    return;
  }
  const text = error instanceof ApiError ? `Error ${error.status}: ${errorText(error)}` : errorText(error);
  if (where) { where.textContent = text; where.hidden = false; } else flash(text, true);
}

async function route() {
  clearTimeout(pollTimer);
  if (!me) { showView("login"); $("login-username").focus(); return; }
  const [path, queryString] = (location.hash.replace(/^#/, "") || "/studies").split("?");
  const query = new URLSearchParams(queryString || "");
  const m = path.match(/^\/studies\/([^/]+)\/analysis$/);
  if (m) return renderAnalysis(decodeURIComponent(m[1]), query.get("bots") === "1");
  return renderStudies();
}

window.addEventListener("hashchange", route);
loadMe().then(route).catch((error) => flash(errorText(error), true));
