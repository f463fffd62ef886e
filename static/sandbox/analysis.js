// The analysis panel at the timeline's cursor: braid word, complexity index and its chart (with
// the cursor), pairwise windings and passing sides, Social Momentum's momenta and chosen
// actions, and the community metric set of the run (Francis et al. 2023).

import { generatorText, wordText } from "../common/format.js";

const TABLE_INTERVAL_MS = 250;

function wordHtml(word, limit = 80) {
  if (!word.length) return document.createTextNode("e");
  const frag = document.createDocumentFragment();
  const shown = word.length > limit ? word.slice(word.length - limit) : word;
  if (shown.length < word.length) frag.append(document.createTextNode("… "));
  shown.forEach((g, k) => {
    const span = document.createElement("span");
    span.className = g > 0 ? "pos" : "neg";
    span.textContent = generatorText(g);
    frag.append(span);
    if (k < shown.length - 1) frag.append(document.createTextNode(" "));
  });
  return frag;
}

export class AnalysisPanel {
  constructor() {
    this.word = document.getElementById("braid-word");
    this.length = document.getElementById("braid-length");
    this.complexity = document.getElementById("complexity-value");
    this.collisions = document.getElementById("collisions");
    this.pairs = document.getElementById("pairs-body");
    this.sm = document.getElementById("sm-panel");
    this.chart = document.getElementById("complexity-chart");
    this.metricsBody = document.getElementById("metrics-body");
    this.metricsScope = document.getElementById("metrics-scope");
    this.at = document.getElementById("analysis-at");
    this.series = [[0, 0]];
    this.cursor = null;
    this.now = 0;
    this.timeLimit = 30;
    this.lastWordKey = "";
    this.lastTables = -Infinity;
    this.tableTimer = null;
    this.latest = null;
  }

  /** A new scene or a reset: nothing of the previous run stays on the panel. */
  reset(timeLimit) {
    this.series = [[0, 0]];
    this.now = 0;
    this.cursor = null;
    this.timeLimit = timeLimit || 30;
    this.lastWordKey = "";
    this.latest = null;
    clearTimeout(this.tableTimer);
    this.tableTimer = null;
    this.word.replaceChildren(document.createTextNode("e"));
    this.word.title = "e";
    this.length.textContent = "0 generators";
    this.complexity.textContent = "0";
    this.collisions.textContent = "0";
    this.pairs.replaceChildren();
    this.drawSocialMomentum([]);
    this.setMetrics(null);
    this.at.textContent = "";
    this.drawChart();
  }

  /**
   * Show the analysis `a` (a source's analysisAt, timeline.js) at time `t` (s) with the
   * complexity steps `series` ([t, c] pairs) and the end of the time axis `now` (s).
   */
  show(a, { series, t, now, live }) {
    this.series = series;
    this.now = now;
    this.cursor = live ? null : t;
    this.at.textContent = live ? "· live" : `· at t = ${t.toFixed(1)} s`;
    if (!a) { this.drawChart(); return; }
    const key = a.word.join(",");
    if (key !== this.lastWordKey) {
      this.lastWordKey = key;
      this.word.replaceChildren(wordHtml(a.word));
      this.word.title = wordText(a.word);
    }
    this.length.textContent = a.braid_error ? `(${a.braid_error})` : `${a.word.length} generators`;
    this.complexity.textContent = a.complexity === null ? "undefined" : a.complexity.toFixed(3);
    this.collisions.textContent = a.collisions === null || a.collisions === undefined ? "—" : String(a.collisions);
    this.drawChart();
    // the tables can be long (n(n-1)/2 pairs): rebuilt at most every TABLE_INTERVAL_MS
    this.latest = a;
    const wait = this.lastTables + TABLE_INTERVAL_MS - performance.now();
    if (wait <= 0) this.drawTables();
    else if (!this.tableTimer) this.tableTimer = setTimeout(() => this.drawTables(), wait);
  }

  drawTables() {
    clearTimeout(this.tableTimer);
    this.tableTimer = null;
    this.lastTables = performance.now();
    if (!this.latest) return;
    this.drawPairs(this.latest.pairs);
    if (this.latest.sm === null) this.smNote("Social Momentum's reasoning is not recorded in a replay.");
    else this.drawSocialMomentum(this.latest.sm || []);
  }

  smNote(text) {
    const p = document.createElement("p");
    p.className = "muted small";
    p.textContent = text;
    this.sm.replaceChildren(p);
  }

  /** The community metric set (a protocol.MetricsOut), or null to clear it. */
  setMetrics(m) {
    if (!m) {
      this.metricsBody.replaceChildren();
      this.metricsScope.textContent = "Shown when the run pauses, steps or ends.";
      return;
    }
    this.metricsScope.textContent = `At t = ${m.t.toFixed(1)} s: ${m.scope}.`;
    const rows = Object.entries(m.values).map(([name, value]) => {
      const tr = document.createElement("tr");
      const text = value === null ? "—" : typeof value === "number" ? String(Number(value.toFixed(3)))
        : String(value);
      tr.innerHTML = `<td></td><td class="num"></td>`;
      tr.firstChild.textContent = name.replaceAll("_", " ");
      tr.lastChild.textContent = text;
      tr.dataset.metric = name;
      return tr;
    });
    this.metricsBody.replaceChildren(...rows);
  }

  drawPairs(pairs) {
    const rows = pairs.map((p) => {
      const tr = document.createElement("tr");
      const arrow = p.side === "left" ? "left ↺" : p.side === "right" ? "right ↻" : "—";
      tr.innerHTML = `<td>${p.i}–${p.j}</td><td class="num">${p.w.toFixed(3)}</td>` +
        `<td class="side-${p.side}">${arrow}</td>`;
      return tr;
    });
    this.pairs.replaceChildren(...rows);
  }

  drawSocialMomentum(groups) {
    const agents = groups.flatMap((g) => g.agents || []);
    if (!agents.length) {
      const p = document.createElement("p");
      p.className = "muted small";
      p.textContent = groups.length ? "Social Momentum has not decided yet." : "No agent uses Social Momentum.";
      this.sm.replaceChildren(p);
      return;
    }
    const table = document.createElement("table");
    table.className = "sm";
    table.innerHTML = "<thead><tr><th>agent</th><th>action</th><th>velocity</th><th>score</th>" +
      "<th>momenta L<sub>ij</sub> (m²/s)</th></tr></thead>";
    const body = document.createElement("tbody");
    for (const a of agents) {
      const tr = document.createElement("tr");
      const momenta = Object.entries(a.momenta).map(([j, m]) => `${j}: ${m.toFixed(2)}`).join(", ") || "—";
      const v = a.velocity.length ? `(${a.velocity[0].toFixed(2)}, ${a.velocity[1].toFixed(2)})` : "—";
      tr.innerHTML = `<td>${a.agent}</td><td>#${a.action}${a.fallback ? " ⚠" : ""}</td><td>${v}</td>` +
        `<td>${a.score === null ? "—" : a.score.toFixed(3)}</td><td></td>`;
      tr.lastChild.textContent = momenta;
      if (a.fallback) tr.title = "no collision-free action: the max-clearance fallback was taken";
      body.append(tr);
    }
    table.append(body);
    this.sm.replaceChildren(table);
  }

  drawChart() {
    const c = this.chart, ctx = c.getContext("2d");
    const w = c.width, h = c.height, left = 34, bottom = 22, top = 8, right = 8;
    ctx.clearRect(0, 0, w, h);
    const tMax = Math.max(5, this.now * 1.1, ...this.series.map((s) => s[0]));
    const cMax = Math.max(2, ...this.series.map((s) => s[1])) * 1.15;
    const x = (t) => left + (t / tMax) * (w - left - right);
    const y = (v) => h - bottom - (v / cMax) * (h - bottom - top);
    ctx.strokeStyle = "#c6ccd5"; ctx.lineWidth = 1; ctx.fillStyle = "#5e6875";
    ctx.font = "10px system-ui, sans-serif";
    ctx.beginPath(); ctx.moveTo(left, top); ctx.lineTo(left, h - bottom); ctx.lineTo(w - right, h - bottom); ctx.stroke();
    for (let v = 0; v <= cMax; v += Math.max(1, Math.round(cMax / 4))) {
      ctx.fillText(v.toFixed(0), 6, y(v) + 3);
    }
    const tStep = tMax > 120 ? 30 : tMax > 40 ? 10 : 5;
    for (let t = 0; t <= tMax; t += tStep) ctx.fillText(`${t}s`, x(t) - 6, h - 6);
    if (this.cursor !== null) {  // the timeline's cursor
      ctx.strokeStyle = "#b3261e"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(x(this.cursor), top); ctx.lineTo(x(this.cursor), h - bottom); ctx.stroke();
    }
    ctx.fillText("complexity", left + 4, top + 8);
    // step function of the complexity over time
    ctx.strokeStyle = "#2458c6"; ctx.lineWidth = 2;
    ctx.beginPath();
    let [t0, v0] = this.series[0];
    ctx.moveTo(x(t0), y(v0));
    for (let k = 1; k < this.series.length; k++) {
      const [t1, v1] = this.series[k];
      ctx.lineTo(x(t1), y(v0)); ctx.lineTo(x(t1), y(v1));
      v0 = v1;
    }
    ctx.lineTo(x(Math.max(this.now, this.series[this.series.length - 1][0])), y(v0));
    ctx.stroke();
    this.drawn = (this.drawn || 0) + 1;
  }
}
