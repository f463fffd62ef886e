// The researcher's page of the online interaction sessions (thesis chapter 6): log in (the
// dashboard's account), create sessions (conditions in the next Latin-square row's order),
// watch a session's seats fill, start and stop its trials, drive the robot in TE with the
// keyboard, see the recording's completeness, and run the analysis of §6.3 over the recorded
// trials (Tables 6.1-6.4; expected means with 95 % CIs drawn as Figs. 6.4-6.5).
//
// Routes (location.hash): #/ (the sessions), #/s/{code} (one session).

import { $, node } from "../common/dom.js";
import { api, errorText } from "../common/http.js";
import { loadResearcher, wireLoginForm } from "../common/login.js";
import { loadPalette } from "../common/palette.js";
import { KeyDrive, RoomView } from "./view.js";

let me = null;
let poll = null;
let socket = null;
let current = null;   // the session code shown
let running = null;   // {number, condition, layout} of the running trial
const view = new RoomView($("live-room"));
loadPalette().then((palette) => { view.palette = palette; });
const keys = new KeyDrive((vx, vy, seq) => {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify({ type: "move", vx, vy, seq }));
}, { speed: 0.8, target: $("live-room") });

function flash(text, isError = false) {
  const f = $("flash");
  f.textContent = text;
  f.className = isError ? "flash error" : "flash";
  f.hidden = !text;
}

function showView(name) {
  for (const v of document.querySelectorAll(".view")) v.hidden = v.id !== `view-${name}`;
  document.body.dataset.view = name;
}

async function loadMe() {
  me = await loadResearcher();
  return me;
}

wireLoginForm((researcher) => {
  me = researcher;
  route();
});

// ---------------------------------------------------------------- the list

async function showList() {
  showView("list");
  const data = await api("/api/admin/interaction/sessions");
  $("live-count").textContent = `Trials running on this server: ${data.live} of at most ${data.max_live}.`;
  $("sessions-empty").hidden = data.sessions.length > 0;
  $("sessions-body").replaceChildren(...data.sessions.map((s) => node("tr", { dataset: { code: s.code } },
    node("td", {}, node("a", { href: `#/s/${s.code}` }, s.title), node("br"), node("small", { class: "muted" }, s.code)),
    node("td", {}, `${s.filled} / ${s.seats}`),
    node("td", {}, `${s.order.join(" → ")} (row ${s.order_index + 1})`),
    node("td", {}, `${s.done} / ${s.trials}`),
    node("td", {}, `${s.trial_seconds} s`),
    node("td", {}, new Date(s.created_at).toLocaleString()))));
}

$("create-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const f = new FormData(event.target);
  const conditions = String(f.get("conditions") || "").split(",").map((s) => s.trim()).filter(Boolean);
  try {
    const s = await api("/api/admin/interaction/sessions", { method: "POST", body: {
      title: f.get("title"), seats: Number(f.get("seats")), trial_seconds: Number(f.get("trial_seconds")),
      conditions: conditions.length ? conditions : null } });
    location.hash = `#/s/${s.code}`;
  } catch (error) { flash(errorText(error), true); }
});

// ---------------------------------------------------------------- one session

function joinLink(code) { return `${location.origin}/interaction/${code}`; }

function drawDetail(d) {
  $("s-title").textContent = d.title;
  $("s-link").href = joinLink(d.code);
  $("s-link").textContent = joinLink(d.code);
  $("s-delete").onclick = async () => {
    if (!confirm(`Delete "${d.title}" with its recordings and answers?`)) return;
    try { await api(`/api/admin/interaction/sessions/${d.code}`, { method: "DELETE" }); location.hash = "#/"; }
    catch (error) { flash(errorText(error), true); }
  };
  $("s-order").textContent = `Conditions in this session's order (Latin-square row ${d.order_index + 1}): ${d.order.join(" → ")}; trials of ${d.trial_seconds} s at ${1 / d.dt} steps/s.`;
  const filled = new Map(d.filled.map((s) => [s.seat, s]));
  $("s-seats").replaceChildren(...Array.from({ length: d.seats }, (_, k) => k + 1).map((n) => node("li", {
    class: [filled.has(n) && "joined", d.connected.includes(n) && "connected"].filter(Boolean).join(" "), dataset: { seat: n },
  }, node("span", { class: "dot" }), `H${n}`, node("br"),
  node("small", { class: "muted" }, !filled.has(n) ? "free" : d.connected.includes(n) ? "connected" : "away"))));
  const interrupted = d.trials.filter((t) => t.status === "interrupted").map((t) => t.number);
  $("s-interrupted").hidden = interrupted.length === 0;
  $("s-interrupted").textContent = interrupted.length === 0 ? "" :
    `Trial${interrupted.length > 1 ? "s" : ""} ${interrupted.join(", ")} ${interrupted.length > 1 ? "were" : "was"} interrupted: ${INTERRUPTED}`;
  $("trials-body").replaceChildren(...d.trials.map((t) => {
    const r = t.recording;
    const rec = r.steps ? node("span", { class: r.complete ? "ok" : "bad" },
      `${r.stored} / ${r.expected} ${r.complete ? "✓ complete" : "incomplete"}`) : "–";
    const actions = node("td");
    if (d.running === t.number) {
      actions.append(node("button", { class: "owner-only", onclick: () => act(`/api/admin/interaction/sessions/${d.code}/stop`) }, "Stop"));
    } else if (t.status !== "done" && d.running === null) {
      const free = d.seats - d.filled.length;
      const path = `/api/admin/interaction/sessions/${d.code}/trials/${t.number}/start${free ? "?free_seats=true" : ""}`;
      actions.append(node("button", { class: "primary owner-only", dataset: { start: t.number }, onclick: () => act(path) },
        `${t.status === "stopped" || t.status === "interrupted" ? "Run again" : "Start"}${free ? ` (${free} free seat${free > 1 ? "s" : ""} held)` : ""}`));
    }
    if (r.steps) actions.append(" ", node("a", { href: `/api/admin/interaction/sessions/${d.code}/trials/${t.number}/tracks.csv` }, "tracks.csv"));
    return node("tr", { dataset: { trial: t.number, status: t.status } },
      node("td", {}, String(t.number)),
      node("td", {}, t.teleoperated ? `${t.condition} (teleoperated)` : `${t.condition} (${t.planner})`),
      node("td", { title: t.status === "interrupted" ? INTERRUPTED : "" }, t.status === "interrupted" ? "interrupted ⚠" : t.status),
      node("td", {}, rec),
      node("td", {}, r.steps ? String(r.held) : "–"),
      node("td", {}, t.timing && t.timing.steps_per_s ? `${t.timing.steps_per_s.toFixed(2)} (step ${t.timing.step_ms_median} ms)` : "–"),
      node("td", {}, `${t.questionnaires} / ${d.seats}`),
      actions);
  }));
}

const INTERRUPTED = "The server stopped while this trial ran (a crash or a kill). Its recording up to that moment is kept (and flagged by this status); Run again replaces it.";

async function act(path) {
  try { await api(path, { method: "POST" }); await refresh(); } catch (error) { flash(errorText(error), true); }
}

async function refresh() {
  if (!current) return;
  try { drawDetail(await api(`/api/admin/interaction/sessions/${current}`)); } catch (error) { flash(errorText(error), true); }
}

function watch(code) {
  if (socket) socket.close();
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/api/interaction/${encodeURIComponent(code)}/ws`);
  socket.addEventListener("open", () => socket.send(JSON.stringify({ type: "hello", role: "researcher" })));
  socket.addEventListener("message", (event) => {
    const m = JSON.parse(event.data);
    if (m.type === "welcome" && m.trial) begin(m.trial);
    else if (m.type === "trial_start") begin(m);
    else if (m.type === "frame" && running) {
      view.setFrame(m);
      view.draw();
      $("live-state").textContent = `Trial ${running.number} (${running.condition}) — ${m.t.toFixed(1)} s, ${Math.ceil(m.left)} s left, ${m.gongs} gongs${m.held.some(Boolean) ? `; held: ${m.held.map((h, i) => h ? (i ? `H${i}` : "robot") : null).filter(Boolean).join(", ")}` : ""}`;
    } else if (m.type === "trial_end") {
      $("live-state").textContent = `Trial ${m.number} ${m.status}.`;
      running = null;
      keys.enabled = false;
      $("teleop-note").hidden = true;
      refresh();
    } else if (m.type === "lobby") refresh();
    else if (m.type === "error") flash(m.message, true);
  });
}

function begin(m) {
  running = m;
  view.setLayout(m.layout, m.layout.teleoperated ? 0 : null);
  keys.enabled = m.layout.teleoperated;
  $("teleop-note").hidden = !m.layout.teleoperated;
  if (m.layout.teleoperated) $("live-room").focus();
  refresh();
}

async function showSession(code) {
  showView("session");
  current = code;
  await refresh();
  watch(code);
  poll = setInterval(refresh, 2000);
}

// ---------------------------------------------------------------- the analysis

const TITLES = { robot: "Robot (Table 6.1, Fig. 6.4)", human: "Humans near the robot (Table 6.2, Fig. 6.5)", group: "Group (Table 6.3)", likert: "Likert items (Table 6.4)" };
const fmt = (v, d = 3) => (v === null || v === undefined ? "–" : Number(v).toPrecision(d));
const fmtP = (p) => (p === null || p === undefined ? "–" : p < 1e-4 ? "< 0.0001" : Number(p).toPrecision(3));

/** One panel of a figure: each condition's expected mean with its 95 % CI (SVG). */
function meanPanel(model) {
  const W = 190, H = 170, pad = { l: 42, r: 8, t: 30, b: 26 };
  const ns = "http://www.w3.org/2000/svg";
  const el = (tag, attrs, text) => { const e = document.createElementNS(ns, tag); for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v); if (text !== undefined) e.textContent = text; return e; };
  const svg = el("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, "data-measure": `${model.dataset}:${model.measure}` });
  const ms = model.means.filter((m) => m.mean !== null);
  svg.append(el("text", { x: W / 2, y: 13, "text-anchor": "middle", "font-size": 11, "font-weight": 600 }, `${model.dataset} ${model.measure}`));
  svg.append(el("text", { x: W / 2, y: 25, "text-anchor": "middle", "font-size": 9, fill: "#5e6875" },
    model.anova.f_value === null ? "no model (too few observations)" : `F=${fmt(model.anova.f_value)}, p=${fmtP(model.anova.p_value)}`));
  if (!ms.length) return svg;
  const lo = Math.min(...ms.map((m) => m.low)), hi = Math.max(...ms.map((m) => m.high));
  const span = hi - lo || Math.abs(hi) || 1;
  const y = (v) => pad.t + (H - pad.t - pad.b) * (1 - (v - (lo - 0.1 * span)) / (1.2 * span));
  const x = (k) => pad.l + ((W - pad.l - pad.r) * (k + 0.5)) / model.means.length;
  for (const v of [lo, hi]) {
    svg.append(el("text", { x: pad.l - 4, y: y(v) + 3, "text-anchor": "end", "font-size": 9, fill: "#5e6875" }, fmt(v, 3)));
    svg.append(el("line", { x1: pad.l, x2: W - pad.r, y1: y(v), y2: y(v), stroke: "#eef0f3" }));
  }
  model.means.forEach((m, k) => {
    svg.append(el("text", { x: x(k), y: H - 8, "text-anchor": "middle", "font-size": 10 }, m.condition));
    if (m.mean === null) return;
    svg.append(el("line", { x1: x(k), x2: x(k), y1: y(m.low), y2: y(m.high), stroke: "#2458c6", "stroke-width": 2 }));
    for (const v of [m.low, m.high]) svg.append(el("line", { x1: x(k) - 5, x2: x(k) + 5, y1: y(v), y2: y(v), stroke: "#2458c6", "stroke-width": 2 }));
    svg.append(el("circle", { cx: x(k), cy: y(m.mean), r: 4, fill: "#2458c6" }));
  });
  return svg;
}

function anovaTable(models, levels) {
  return node("table", { class: "anova" },
    node("thead", {}, node("tr", {}, ...["measure", "Sum Sq", "Mean Sq", "NumDF", "DenDF", "F", "Pr(>F)", ...levels.map((l) => `${l} mean ± CI`), "model"].map((h) => node("th", {}, h)))),
    node("tbody", {}, ...models.map((m) => node("tr", {},
      node("td", {}, m.measure), node("td", {}, fmt(m.anova.sum_sq)), node("td", {}, fmt(m.anova.mean_sq)),
      node("td", {}, String(m.anova.num_df)), node("td", {}, fmt(m.anova.den_df)), node("td", {}, fmt(m.anova.f_value)),
      node("td", {}, fmtP(m.anova.p_value)),
      ...levels.map((l) => { const c = m.means.find((x) => x.condition === l); return node("td", {}, c && c.mean !== null ? `${fmt(c.mean)} ± ${fmt(c.high - c.mean, 2)}` : "–"); }),
      node("td", { class: "muted" }, m.model)))));
}

/** A link that saves `text` as a file named `name` (built in the page: nothing is uploaded). */
function saveLink(label, name, type, text) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  return node("a", { class: "button", href: url, download: name }, label);
}

/** One figure's panels side by side as a standalone SVG document. */
function figureSvg(figures) {
  const panels = [...figures.querySelectorAll("svg")];
  const width = panels.reduce((w, p) => w + Number(p.getAttribute("width")) + 8, 0);
  const height = Math.max(...panels.map((p) => Number(p.getAttribute("height"))));
  let x = 0;
  const inner = panels.map((p) => {
    const g = `<g transform="translate(${x},0)">${p.innerHTML}</g>`;
    x += Number(p.getAttribute("width")) + 8;
    return g;
  }).join("");
  return `<svg xmlns="http://www.w3.org/2000/svg" width="${width}" height="${height}" font-family="sans-serif"><rect width="100%" height="100%" fill="#fff"/>${inner}</svg>`;
}

function drawAnalysis(out, r) {
  out.replaceChildren(node("p", { class: "summary" },
    `${r.trials} trials of ${r.sessions} sessions; close-interaction segments (robot within 1 m of a human): robot ${r.segments.robot}, humans ${r.segments.human}; ` +
    `held states ${r.held_states} of ${r.states}; questionnaire answers ${r.answers}.` + (r.skipped.length ? ` Left out: ${r.skipped.map((s) => s.why).join("; ")}.` : "")));
  out.append(node("p", {}, saveLink("Save the results (JSON)", "interaction-analysis.json", "application/json", JSON.stringify(r, null, 1))));
  if (r.levels.length < 2) { out.append(node("p", { class: "muted" }, "The models need trials of at least two conditions.")); return; }
  for (const dataset of ["robot", "human", "group"]) {
    const models = r.models.filter((m) => m.dataset === dataset);
    if (!models.length) continue;
    const figures = node("div", { class: "figures" });
    models.forEach((m) => figures.append(meanPanel(m)));
    const file = { robot: "fig_6_4_robot.svg", human: "fig_6_5_humans.svg", group: "table_6_3_group.svg" }[dataset];
    out.append(node("h3", {}, TITLES[dataset]), anovaTable(models, r.levels), figures,
      node("p", {}, saveLink(`Save the figure (${file})`, file, "image/svg+xml", figureSvg(figures))));
  }
  if (r.directions.length) {
    out.append(node("h3", {}, "The thesis' directions of effects"), node("ul", {}, ...r.directions.map((d) =>
      node("li", {}, `${d.text}: here ${d.which} is ${d.pilot || "–"} (${d.agrees ? "agrees" : "differs"}, ${d.significant ? "significant" : "not significant"})`))));
  }
  if (r.likert.length || Object.keys(r.likert_constant).length) {
    out.append(node("h3", {}, TITLES.likert), anovaTable(r.likert, r.levels));
    const constant = Object.entries(r.likert_constant);
    if (constant.length) out.append(node("p", { class: "muted" }, `Not modelled (every rating the same): ${constant.map(([k, v]) => `${k} = ${v}`).join(", ")}.`));
  }
}

async function analyse(box, codes) {
  const out = box.querySelector(".analysis-out");
  out.replaceChildren(node("p", { class: "muted" }, "Fitting the mixed models in a worker process…"));
  try {
    let job = await api("/api/admin/interaction/analysis", { method: "POST", body: { codes } });
    while (job.state === "running") {
      out.replaceChildren(node("p", { class: "muted" }, `Fitting the mixed models in a worker process… ${job.elapsed_s} s`));
      await new Promise((resolve) => setTimeout(resolve, 700));
      job = await api(`/api/admin/interaction/analysis/${job.job}`);
    }
    if (job.state === "failed") throw new Error(job.error);
    drawAnalysis(out, job.result);
  } catch (error) { out.replaceChildren(node("p", { class: "error" }, errorText(error))); }
}

$("analyse-all").addEventListener("click", () => analyse($("analysis-all"), null));
$("analyse-session").addEventListener("click", () => analyse($("analysis-session"), [current]));

// ---------------------------------------------------------------- routing

async function route() {
  clearInterval(poll);
  if (socket) { socket.close(); socket = null; }
  current = null;
  running = null;
  if (!me && !(await loadMe())) return showView("login");
  const m = location.hash.match(/^#\/s\/([\w-]+)/);
  try {
    if (m) await showSession(m[1]); else await showList();
  } catch (error) { flash(errorText(error), true); }
}

window.addEventListener("hashchange", route);
route();
