// The live sandbox page: one websocket = one simulation on the server (its own thread).
// Everything the page shows comes from the server's messages (server/sandbox/protocol.py).
// One timeline (timeline.js) holds the cursor over the live run or a replayed episode; the
// 2D top view, the analysis panel and the 3D view's time slice follow it.

import { $ } from "../common/dom.js";
import { api, errorText, setCsrf } from "../common/http.js";
import { AnalysisPanel } from "./analysis.js";
import { setUpCrowds } from "./crowds.js";
import { LiveSource, ReplaySource, Timeline } from "./timeline.js";
import { TopView, bounds } from "./topview.js";
import { SPLIT_MIN_PX, setUpViews } from "./views.js";

/** The 3D view's time slice follows the cursor at most this often, ms. */
const CURSOR_INTERVAL_MS = 80;
const DEFAULT_3D_TITLE = "Space-time braid (3D, time upward)";

const state = {
  ws: null,
  session: null,
  planners: [],            // describe() of every registered planner
  generators: [],
  scenario: null,          // the scenario the server runs
  draft: null,             // {workspace, agents, dt, time_limit}
  status: { playing: false, done: false, teleop: null, step: 0, t: 0 },
  keys: new Set(),
  drive: [0, 0],
  latencies: [],
  clockOffset: 0,
  metrics: null,           // the live run's latest metrics message
  viewMode: null,
};

const view = new TopView($("topview"), { onEdit: (agents) => sendSetup(agents), onPlace: placeAgent });
const setViewMode = setUpViews(state, view);
const panel = new AnalysisPanel();
const live = new LiveSource();
const timeline = new Timeline({ onRender: renderAt, onState: timelineState });

// ------------------------------------------------------------------ the timeline

let cursorSent = -1, cursorTimer = null, lastCursorAt = 0, drawPending = false;

/** Draw sample k of the timeline's source: top view, analysis, clock, 3D time slice. */
function renderAt(k) {
  const source = timeline.source;
  const t = source.time(k);
  const following = source === live && timeline.following;
  view.showAt(source, k);
  const a = source.analysisAt(k);
  if (a && a.arrived) view.arrived = a.arrived;
  panel.show(a, { series: source.series, t, now: source.duration(), live: following });
  const range = $("tl-range");
  range.max = String(Math.max(0, source.count() - 1));
  range.value = String(k);
  $("tl-time").textContent = `${t.toFixed(1)} / ${source.duration().toFixed(1)} s`;
  if (source === live) {
    const frame = live.frames[k];
    $("clock").textContent = `t = ${t.toFixed(1)} s · step ${frame ? frame.k : 0}` +
      (state.status.done ? " · finished" : "") + (following ? "" : " · reviewing");
  } else {
    $("clock").textContent = `replay · t = ${t.toFixed(1)} s of ${source.duration().toFixed(1)} s`;
  }
  sendCursor(t);
}

/** Redraw the following cursor at the next animation frame (many frames a second: one draw). */
function scheduleRender() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(() => { drawPending = false; if (timeline.source) timeline.render(); });
}

function sendCursor(t) {
  if (Math.abs(t - cursorSent) < 1e-6) return;
  const now = performance.now();
  clearTimeout(cursorTimer);
  const go = () => { cursorSent = t; lastCursorAt = performance.now(); send({ type: "cursor", t: Math.max(0, t) }); };
  if (now - lastCursorAt >= CURSOR_INTERVAL_MS) go();
  else cursorTimer = setTimeout(go, CURSOR_INTERVAL_MS - (now - lastCursorAt));
}

function timelineState() {
  const source = timeline.source;
  $("tl-play").textContent = timeline.playing ? "❚❚" : "▶︎";
  $("tl-play").setAttribute("aria-label", timeline.playing ? "pause timeline" : "play timeline");
  $("tl-live").setAttribute("aria-pressed", String(source === live && timeline.following));
  $("tl-live").disabled = source !== live;
  $("tl-source").textContent = source ? (source === live ? "live run" : `replay: ${source.title}`) : "";
  const range = $("tl-range");
  if (source) range.max = String(Math.max(0, source.count() - 1));
}

/** Back to the live run on the timeline (after a replay). */
function showLive() {
  if (timeline.source === live) return;
  view.highlight = null;
  if (state.scenario) applyScene(state.scenario);
  timeline.setSource(live, { follow: true });
  if (state.metrics) panel.setMetrics(state.metrics);
}

/** The top view's scene: workspace, agents (and a crowd's recorded pedestrians). */
function applyScene(m) {
  view.setScenario({ ...m.workspace, outline: m.outline }, m.agents);
  view.hideGoals = m.agents.map((a) => a.planner === "");
}

// ------------------------------------------------------------------ messages

function showMessage(text, kind = "error") {
  const box = $("message");
  box.textContent = text;
  box.className = kind === "error" ? "message" : "message info";
  box.hidden = !text;
}

function send(message) {
  if (state.ws && state.ws.readyState === WebSocket.OPEN) state.ws.send(JSON.stringify(message));
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${scheme}://${location.host}/api/sandbox/ws`);
  state.ws = ws;
  ws.addEventListener("open", () => setConnection("connected", "ok"));
  ws.addEventListener("close", (event) => {
    setConnection("disconnected", "bad");
    setControls(false);
    if (event.code === 1013) return; // the session-limit message is already shown
    if (!$("message").textContent) showMessage("The connection to the sandbox closed. Reload the page to start a new session.");
  });
  ws.addEventListener("message", (event) => {
    let message;
    try { message = JSON.parse(event.data); } catch { return; }
    handle(message);
  });
}

function setConnection(text, kind) {
  const pill = $("connection");
  pill.textContent = text;
  pill.className = `pill ${kind}`;
}

function handle(m) {
  switch (m.type) {
    case "hello": return onHello(m);
    case "scenario": return onScenario(m);
    case "status": return onStatus(m);
    case "frames": return onFrames(m);
    case "error": return onError(m);
    case "replay": return onReplay(m);
    case "timeline": return onTimeline(m);
    case "metrics": return onMetrics(m);
    case "pong": return undefined;
    default: return undefined;
  }
}

function onHello(m) {
  state.session = m.session;
  const base = `/api/sandbox/${encodeURIComponent(m.session)}`;
  $("dl-npz").href = `${base}/episode.npz`;
  $("dl-json").href = `${base}/episode.json`;
  $("dl-mcap").href = `${base}/episode.mcap`;
  $("dl-mp4").href = `${base}/episode.mp4`;
  const frame = $("viser-frame");
  if (m.viser_url) {
    frame.src = m.viser_url;
    frame.hidden = false;
    $("braid3d-note").textContent = "Drag to orbit, scroll to zoom; the panel in the view has Fit to view, " +
      "the layers and a legend. The frame marks the timeline's cursor.";
  } else {
    $("braid3d-note").textContent = m.viser_error || "The 3D view is not available on this server.";
  }
  $("generate").disabled = false;
  // start with something to look at
  generate();
}

function onScenario(m) {
  state.scenario = m;
  state.crowd = m.agents.some((a) => a.planner === "");
  state.draft = { workspace: m.workspace, agents: m.agents.map((a) => ({ ...a, params: { ...a.params } })),
    dt: m.dt, time_limit: m.time_limit, seed: m.seed, name: m.name };
  state.metrics = null;
  view.highlight = null;
  applyScene(m);
  panel.reset(m.time_limit);
  live.reset();
  timeline.pause();
  timeline.setSource(live, { follow: true });
  $("braid3d-title").textContent = DEFAULT_3D_TITLE;
  $("back-live").disabled = true;
  $("projection-note").textContent = m.braid_agents
    ? `Real crowd: the braid is over the ${m.braid_agents.length} agent${m.braid_agents.length === 1 ? "" : "s"} present throughout the run ` +
      `(${m.braid_agents.join(", ")}; a braid needs the same strands from start to end). Projection onto x.`
    : "Projection onto the x axis; σᵢ: the left strand passes on the +y side.";
  syncWorkspaceForm(m.workspace);
  renderAgents();
  renderTeleopOptions();
  setControls(true);
  showMessage("");
}

function onStatus(m) {
  state.status = m;
  $("play").textContent = m.playing ? "Pause" : "Play";
  $("play").disabled = !state.scenario || (m.done && !m.playing);
  view.teleop = m.teleop;
  view.editable = m.step === 0 && !m.playing && !state.crowd && timeline.source === live;
  $("teleop").value = m.teleop === null ? "" : String(m.teleop);
  if (timeline.source === live && timeline.following) {
    $("clock").textContent = `t = ${m.t.toFixed(1)} s · step ${m.step}${m.done ? " · finished" : ""}`;
  }
  if (m.done) showMessage("The run is over (every agent arrived or the time limit passed). Reset to run it again.", "info");
  view.draw();
}

function onFrames(m) {
  if (!m.frames.length) return;
  const now = Date.now() / 1000;
  for (const f of m.frames) state.latencies.push((now - f.ts) * 1000);
  if (state.latencies.length > 60) state.latencies.splice(0, state.latencies.length - 60);
  const last = m.frames[m.frames.length - 1];
  if (last.k > 0) view.editable = false;
  live.addFrames(m.frames);
  if (m.analysis) live.addAnalysis(m.analysis);
  timeline.grew();
  if (timeline.source === live && timeline.following) scheduleRender();
  const sorted = [...state.latencies].sort((a, b) => a - b);
  $("latency").textContent = `step → page ${sorted[Math.floor(sorted.length / 2)].toFixed(0)} ms (median)`;
  const t = state.status.teleop;
  if (t !== null && last.p[t]) {
    $("teleop-readout").textContent = `agent ${t} at (${last.p[t][0].toFixed(2)}, ${last.p[t][1].toFixed(2)})`;
    $("teleop-readout").dataset.x = last.p[t][0];
    $("teleop-readout").dataset.y = last.p[t][1];
  }
}

function onError(m) {
  const where = m.field ? ` [${m.field}]` : "";
  showMessage(`${m.message}${m.code === "invalid_scenario" && where && !m.message.includes(m.field) ? where : ""}`);
  if (m.code === "session_limit") {
    setControls(false);
    $("generate").disabled = true;
  }
  if (m.code === "invalid_scenario" && state.draft) {
    view.setDraft(state.draft.workspace, state.draft.agents, true);
    renderAgents();
  }
}

function onReplay(m) {
  $("back-live").disabled = m.title === null;
  $("braid3d-title").textContent = m.title === null ? DEFAULT_3D_TITLE
    : `Space-time braid — replay: ${m.title}`;
  if (m.title === null) showLive();
}

/** A replayed episode for the timeline: the top view and the analysis follow it. */
function onTimeline(m) {
  const source = new ReplaySource(m);
  timeline.pause();
  view.highlight = m.highlight;
  view.setScenario({ ...m.workspace, outline: m.outline },
    m.radii.map((r, i) => ({ start: m.p[0][i] || m.goals[i], goal: m.goals[i], radius: r, planner: m.planners[i] })));
  view.hideGoals = m.planners.map((name) => name === "");
  view.editable = false;
  panel.reset(m.duration);
  timeline.setSource(source, { follow: false, start: 0 });
  $("back-live").disabled = false;
  timeline.play();
}

function onMetrics(m) {
  state.metrics = m;
  if (timeline.source === live) panel.setMetrics(m);
}

// ------------------------------------------------------------------ set-up

function plannerOptions(select, selected) {
  select.replaceChildren(...state.planners.map((p) => {
    const o = document.createElement("option");
    o.value = p.name; o.textContent = p.name; o.title = p.summary;
    if (p.name === selected) o.selected = true;
    return o;
  }));
}

function renderGeneratorOptions() {
  const g = state.generators.find((x) => x.name === $("generator").value);
  $("generator-summary").textContent = g ? g.summary : "";
  const box = $("gen-options");
  box.replaceChildren(...Object.entries(g ? g.options : {}).map(([name, value]) => {
    const label = document.createElement("label");
    label.textContent = name.replaceAll("_", " ");
    const input = document.createElement("input");
    input.type = "number"; input.step = "any"; input.value = value; input.dataset.option = name;
    input.dataset.default = value;
    label.append(input);
    return label;
  }));
}

function generate() {
  const options = {};
  for (const input of $("gen-options").querySelectorAll("input")) {
    if (input.value !== input.dataset.default && input.value !== "") options[input.dataset.option] = Number(input.value);
  }
  send({ type: "generate", generator: $("generator").value, n: Number($("gen-n").value),
    seed: Number($("gen-seed").value), planner: $("gen-planner").value, options });
}

function workspaceFromForm() {
  const kind = $("ws-kind").value;
  return kind === "circle" ? { kind, diameter: Number($("ws-diameter").value), center: [0, 0] }
    : { kind, width: Number($("ws-width").value), height: Number($("ws-height").value), center: [0, 0] };
}

function syncWorkspaceForm(ws) {
  $("ws-kind").value = ws.kind;
  if (ws.kind === "circle") $("ws-diameter").value = ws.diameter;
  else { $("ws-width").value = ws.width; $("ws-height").value = ws.height; }
  showKindFields();
}

function showKindFields() {
  const kind = $("ws-kind").value;
  for (const el of document.querySelectorAll("[data-kind]")) el.hidden = el.dataset.kind !== kind;
}

function sendSetup(agents = state.draft ? state.draft.agents : [], workspace = state.draft ? state.draft.workspace : workspaceFromForm()) {
  const draft = state.draft || { dt: 0.1, time_limit: 60, seed: 0, name: "sandbox" };
  state.draft = { ...draft, workspace, agents };
  if (!agents.length) {
    view.setDraft(workspace, agents);
    showMessage("Click in the workspace to place agents (placement is on).", "info");
    return;
  }
  send({ type: "setup", workspace, dt: draft.dt || 0.1, time_limit: draft.time_limit || 60,
    seed: draft.seed || 0, name: "sandbox",
    agents: agents.map((a) => ({ start: a.start, goal: a.goal, planner: a.planner, params: a.params || {},
      radius: a.radius || 0.3, speed: a.speed || 1.0 })) });
}

function placeAgent(point) {
  const workspace = state.draft ? state.draft.workspace : workspaceFromForm();
  const [cx, cy] = workspace.center || [0, 0];
  const goal = [Math.round((2 * cx - point[0]) * 100) / 100, Math.round((2 * cy - point[1]) * 100) / 100];
  const agents = [...(state.draft ? state.draft.agents : []),
    { start: point, goal, planner: $("gen-planner").value, params: {}, radius: 0.3, speed: 1.0 }];
  sendSetup(agents, workspace);
}

function paramInput(spec, value, onChange) {
  const label = document.createElement("label");
  label.textContent = spec.name;
  label.title = spec.doc;
  let input;
  if (spec.choices) {
    input = document.createElement("select");
    for (const c of spec.choices) {
      const o = document.createElement("option");
      o.value = c; o.textContent = c; if (c === value) o.selected = true;
      input.append(o);
    }
    input.addEventListener("change", () => onChange(input.value));
  } else if (typeof spec.default === "boolean") {
    input = document.createElement("input");
    input.type = "checkbox"; input.checked = Boolean(value);
    input.addEventListener("change", () => onChange(input.checked));
  } else if (typeof spec.default === "number") {
    input = document.createElement("input");
    input.type = "number"; input.step = "any"; input.value = value;
    if (spec.low !== null) input.min = spec.low;
    if (spec.high !== null) input.max = spec.high;
    input.addEventListener("change", () => onChange(input.value === "" ? spec.default : Number(input.value)));
  } else {
    input = document.createElement("input");
    input.value = value;
    input.addEventListener("change", () => onChange(input.value));
  }
  input.dataset.param = spec.name;
  label.append(input);
  return label;
}

function renderAgents() {
  const agents = state.draft ? state.draft.agents : [];
  $("agent-count").textContent = `(${agents.length})`;
  const rows = agents.map((agent, i) => {
    const tr = document.createElement("tr");
    tr.dataset.agent = i;
    const idx = document.createElement("td");
    idx.innerHTML = `<span class="swatch" style="background:${view.colour(i)}"></span>${i}`;
    const plannerCell = document.createElement("td");
    const select = document.createElement("select");
    select.className = "agent-planner";
    select.setAttribute("aria-label", `planner of agent ${i}`);
    plannerOptions(select, agent.planner);
    select.addEventListener("change", () => {
      agent.planner = select.value; agent.params = {};
      sendSetup();
    });
    plannerCell.append(select);
    const paramsCell = document.createElement("td");
    const spec = state.planners.find((p) => p.name === agent.planner);
    if (spec && spec.params.length) {
      const details = document.createElement("details");
      const changed = Object.keys(agent.params || {}).length;
      details.innerHTML = `<summary>${changed ? `${changed} set` : "defaults"}</summary>`;
      const box = document.createElement("div");
      box.className = "params";
      for (const p of spec.params) {
        const value = agent.params && p.name in agent.params ? agent.params[p.name] : p.default;
        box.append(paramInput(p, value, (v) => {
          agent.params = { ...(agent.params || {}), [p.name]: v };
          if (v === p.default) delete agent.params[p.name];
          sendSetup();
        }));
      }
      details.append(box);
      paramsCell.append(details);
    } else {
      paramsCell.innerHTML = '<span class="muted small">none</span>';
    }
    const teleCell = document.createElement("td");
    const radio = document.createElement("input");
    radio.type = "radio"; radio.name = "teleop-radio"; radio.checked = state.status.teleop === i;
    radio.setAttribute("aria-label", `teleoperate agent ${i}`);
    // the keys drive the agent, not the radio group: focus goes to the top view at once
    radio.addEventListener("change", () => { send({ type: "teleop", agent: i }); $("topview").focus(); });
    teleCell.append(radio);
    if (agent.planner === "") {  // a real crowd's recorded pedestrian: nothing to set
      const id = state.crowdIds ? state.crowdIds[i] : null;
      plannerCell.replaceChildren(document.createTextNode("recorded"));
      plannerCell.className = "muted small";
      paramsCell.innerHTML = `<span class="muted small">${id === null ? "" : "pedestrian"}</span>`;
      teleCell.replaceChildren();
      tr.append(idx, plannerCell, paramsCell, teleCell, document.createElement("td"));
      return tr;
    }
    const rmCell = document.createElement("td");
    const rm = document.createElement("button");
    rm.type = "button"; rm.className = "remove"; rm.textContent = "×"; rm.title = `remove agent ${i}`;
    rm.addEventListener("click", () => sendSetup(agents.filter((_, k) => k !== i)));
    rmCell.append(rm);
    tr.append(idx, plannerCell, paramsCell, teleCell, rmCell);
    return tr;
  });
  $("agents-body").replaceChildren(...rows);
}

function renderTeleopOptions() {
  const select = $("teleop");
  const agents = state.scenario ? state.scenario.agents : [];
  const n = agents.length;
  const options = [new Option("nobody", "")];
  for (let i = 0; i < n; i++) if (agents[i].planner !== "") options.push(new Option(`agent ${i}`, String(i)));
  select.replaceChildren(...options);
  select.value = state.status.teleop === null || state.status.teleop >= n ? "" : String(state.status.teleop);
}

function setControls(enabled) {
  for (const id of ["play", "step", "reset", "replay-session"]) $(id).disabled = !enabled;
}

// ------------------------------------------------------------------ teleoperation

const KEYS = {
  ArrowUp: [0, 1], KeyW: [0, 1], ArrowDown: [0, -1], KeyS: [0, -1],
  ArrowLeft: [-1, 0], KeyA: [-1, 0], ArrowRight: [1, 0], KeyD: [1, 0],
};

function typing(target) {
  return target && (target.tagName === "INPUT" || target.tagName === "SELECT" || target.tagName === "TEXTAREA");
}

function updateDrive() {
  let x = 0, y = 0;
  for (const code of state.keys) { x += KEYS[code][0]; y += KEYS[code][1]; }
  x = Math.max(-1, Math.min(1, x)); y = Math.max(-1, Math.min(1, y));
  const norm = Math.hypot(x, y) || 1;
  const drive = [x / norm, y / norm];
  if (drive[0] !== state.drive[0] || drive[1] !== state.drive[1]) {
    state.drive = drive;
    send({ type: "drive", x: drive[0], y: drive[1] });
  }
}

document.addEventListener("keydown", (e) => {
  if (!(e.code in KEYS) || typing(e.target) || state.status.teleop === null) return;
  e.preventDefault();
  state.keys.add(e.code);
  updateDrive();
});
document.addEventListener("keyup", (e) => {
  if (!(e.code in KEYS)) return;
  state.keys.delete(e.code);
  updateDrive();
});
window.addEventListener("blur", () => { state.keys.clear(); updateDrive(); });

// ------------------------------------------------------------------ 3D replays

async function loadStimuli() {
  try {
    const me = await api("/api/auth/me");
    setCsrf(me.csrf_token);   // a researcher logged in on the dashboard may replay stimuli
    const data = await api("/api/sandbox/stimuli");
    const select = $("stimulus-select");
    const options = [new Option(`study stimuli (${data.stimuli.length})…`, "")];
    for (const s of data.stimuli) {
      const o = new Option(`${s.study} · ${s.key} · ${s.planner} · C=${s.complexity.toFixed(2)}`, JSON.stringify({ study: s.study, key: s.key }));
      o.disabled = !s.replayable;
      options.push(o);
    }
    select.replaceChildren(...options);
  } catch (error) {
    const select = $("stimulus-select");
    select.replaceChildren(new Option("study stimuli: log in on the dashboard", ""));
    select.disabled = true;
  }
}

async function replay(kind, body) {
  if (!state.session) return;
  try {
    const result = await api(`/api/sandbox/${encodeURIComponent(state.session)}/replay/${kind}`, { method: "POST", body });
    showMessage(result.views
      ? `Now replaying ${result.title} (${result.duration.toFixed(1)} s) on the timeline and in the 3D view.`
      : `Now replaying ${result.title} (${result.duration.toFixed(1)} s) on the timeline; the 3D view ` +
        `shows it as soon as it is open (it connects when it is first drawn).`, "info");
  } catch (error) {
    showMessage(`Replay refused: ${errorText(error)}`);
  }
}

// ------------------------------------------------------------------ wiring

$("generate-form").addEventListener("submit", (e) => { e.preventDefault(); generate(); });
$("generator").addEventListener("change", () => {
  renderGeneratorOptions();
  const g = state.generators.find((x) => x.name === $("generator").value);
  if (g) $("ws-kind").value = g.workspace;
  showKindFields();
});
$("ws-kind").addEventListener("change", showKindFields);
$("apply-workspace").addEventListener("click", () => sendSetup(state.draft ? state.draft.agents : [], workspaceFromForm()));
$("place-toggle").addEventListener("click", () => {
  view.placing = !view.placing;
  $("place-toggle").setAttribute("aria-pressed", String(view.placing));
  $("topview").classList.toggle("placing", view.placing);
});
$("clear-agents").addEventListener("click", () => {
  view.placing = true;
  $("place-toggle").setAttribute("aria-pressed", "true");
  $("topview").classList.add("placing");
  sendSetup([], state.draft ? state.draft.workspace : workspaceFromForm());
});
$("play").addEventListener("click", () => send({ type: state.status.playing ? "pause" : "play" }));
$("step").addEventListener("click", () => send({ type: "step" }));
$("reset").addEventListener("click", () => send({ type: "reset" }));
$("speed").addEventListener("change", () => send({ type: "speed", value: Number($("speed").value) }));
$("teleop").addEventListener("change", () => {
  const v = $("teleop").value;
  send({ type: "teleop", agent: v === "" ? null : Number(v) });
  $("topview").focus();
});
$("replay-session").addEventListener("click", () => replay("session"));
$("replay-file").addEventListener("change", () => {
  const file = $("replay-file").files[0];
  if (!file) return;
  const form = new FormData();
  form.append("file", file);
  replay("upload", form);
  $("replay-file").value = "";
});
$("stimulus-select").addEventListener("change", () => { $("replay-stimulus").disabled = !$("stimulus-select").value; });
$("replay-stimulus").addEventListener("click", () => {
  const v = $("stimulus-select").value;
  if (v) replay("stimulus", JSON.parse(v));
});
$("back-live").addEventListener("click", () => { send({ type: "live" }); showLive(); });

// the timeline
$("tl-range").addEventListener("input", () => timeline.scrub(Number($("tl-range").value)));
$("tl-back").addEventListener("click", () => timeline.step(-1));
$("tl-fwd").addEventListener("click", () => timeline.step(1));
$("tl-play").addEventListener("click", () => timeline.toggle());
$("tl-live").addEventListener("click", () => timeline.follow());
$("tl-loop").addEventListener("change", () => { timeline.loop = $("tl-loop").checked; });
$("tl-speed").addEventListener("change", () => {
  const playing = timeline.playing;
  timeline.pause();
  timeline.speed = Number($("tl-speed").value);
  if (playing) timeline.play();
});

async function main() {
  $("generate").disabled = true;
  try {
    const [planners, generators, constants] = await Promise.all(
      [api("/api/sandbox/planners"), api("/api/sandbox/generators"), api("/api/constants")]);
    state.planners = planners.planners;
    state.generators = generators.generators;
    view.palette = constants.palette;   // the server's agent colours (its 3D views use them too)
  } catch (error) {
    showMessage(`Could not load the planner registry and the palette: ${errorText(error)}`);
    return;
  }
  $("generator").replaceChildren(...state.generators.map((g) => new Option(g.name, g.name)));
  plannerOptions($("gen-planner"), state.planners.some((p) => p.name === "sm") ? "sm" : state.planners[0].name);
  renderGeneratorOptions();
  setViewMode($("view").clientWidth >= SPLIT_MIN_PX ? "split" : "2d");
  view.draw();
  connect();
  loadStimuli();
  setUpCrowds((scene, id) => send({ type: "crowd", scene, replace: [id], planner: $("gen-planner").value }));
}

// exposed for debugging in the console and for tests
window.sandbox = { state, view, panel, send, bounds, timeline, live };
main();
