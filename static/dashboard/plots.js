// A small SVG plotting kit for the analysis page (no external libraries).
//
// plot(figure, spec) draws a scatter/line chart into a <figure>:
//   spec = {
//     title, xLabel, yLabel,
//     series: [{name, color, marker: "circle"|"cross"|"square", points: [{x, y, title?}]}],
//     fits:   [{name, color, x: [...], y: [...], lower?: [...], upper?: [...]}],  // line + band
//     notes:  ["slope = …", …],   // shown as the figure caption
//     xDomain?, yDomain?: [min, max],
//     yFloor?: a value nothing is drawn below (bands clipped to it; e.g. 0 for times),
//     yTicks?: [{value, label}],  // named ticks instead of numbers (a categorical axis)
//     width?, height?, margin?: {left, ...},  // the SVG's size (default 640 x 400)
//     emptyText?: what the plot area says when there is no point (e.g. "no answers yet")
//   }
// Elements carry classes for tests and styling: .point, .fit-line, .ci-band, .axis.

const SVG = "http://www.w3.org/2000/svg";
const WIDTH = 640, HEIGHT = 400;
const MARGIN = { top: 50, right: 22, bottom: 52, left: 66 };

function el(name, attrs = {}, text) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) node.setAttribute(k, String(v));
  if (text !== undefined) node.textContent = text;
  return node;
}

/** "Nice" tick values covering [lo, hi] (about `count` of them). */
export function ticks(lo, hi, count = 6) {
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [];
  if (lo === hi) { lo -= 1; hi += 1; }
  const raw = (hi - lo) / Math.max(1, count);
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Number(v.toPrecision(12)));
  return out;
}

function extent(values, pad = 0.06) {
  const finite = values.filter(Number.isFinite);
  if (!finite.length) return [0, 1];
  let lo = Math.min(...finite), hi = Math.max(...finite);
  if (lo === hi) { lo -= 0.5; hi += 0.5; }
  const d = (hi - lo) * pad;
  return [lo - d, hi + d];
}

export function fmt(x, digits = 3) {
  if (x === null || x === undefined || Number.isNaN(x)) return "–";
  if (!Number.isFinite(x)) return String(x);
  const a = Math.abs(x);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return x.toExponential(2);
  return Number(x.toFixed(digits)).toString();
}

export function fmtP(p) {
  if (p === null || p === undefined || Number.isNaN(p)) return "p = –";
  return p < 0.001 ? "p < 0.001" : `p = ${fmt(p, 4)}`;
}

function marker(kind, x, y, color, title, cls = "point") {
  let node;
  if (kind === "cross") {
    const s = 4.5;
    node = el("path", { d: `M${x - s},${y - s}L${x + s},${y + s}M${x - s},${y + s}L${x + s},${y - s}`,
      stroke: color, "stroke-width": 2, fill: "none", class: cls });
  } else if (kind === "square") {
    node = el("rect", { x: x - 4, y: y - 4, width: 8, height: 8, fill: color, "fill-opacity": 0.8, class: cls });
  } else {
    node = el("circle", { cx: x, cy: y, r: 4.5, fill: color, "fill-opacity": 0.75, stroke: "#fff", "stroke-width": 1, class: cls });
  }
  if (title) node.append(el("title", {}, title));
  return node;
}

export function plot(figure, spec) {
  figure.replaceChildren();
  const W = spec.width || WIDTH, H = spec.height || HEIGHT;
  const M = { ...MARGIN, ...(spec.margin || {}) };
  const series = spec.series || [];
  const floor = Number.isFinite(spec.yFloor) ? spec.yFloor : null;
  const clipToFloor = (values) => (floor === null || !Array.isArray(values) ? values : values.map((v) => Math.max(floor, v)));
  const fits = (spec.fits || []).filter((f) => f && Array.isArray(f.x) && f.x.length >= 2)
    .map((f) => ({ ...f, lower: clipToFloor(f.lower), upper: clipToFloor(f.upper) }));
  const xs = [], ys = [];
  for (const s of series) for (const p of s.points) { xs.push(p.x); ys.push(p.y); }
  for (const f of fits) { xs.push(...f.x); ys.push(...f.y, ...(f.lower || []), ...(f.upper || [])); }
  const [x0, x1] = spec.xDomain || extent(xs);
  let [y0, y1] = spec.yDomain || extent(ys, 0.08);
  if (floor !== null && !spec.yDomain && y0 < floor) y0 = floor - (y1 - floor) * 0.03;
  const px = (x) => M.left + ((x - x0) / (x1 - x0)) * (W - M.left - M.right);
  const py = (y) => H - M.bottom - ((y - y0) / (y1 - y0)) * (H - M.top - M.bottom);

  const svg = el("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", class: "chart",
    "aria-label": spec.title || "plot", preserveAspectRatio: "xMidYMid meet" });
  const clipId = `clip-${Math.random().toString(36).slice(2)}`;
  const defs = el("defs");
  const clip = el("clipPath", { id: clipId });
  clip.append(el("rect", { x: M.left, y: M.top, width: W - M.left - M.right, height: H - M.top - M.bottom }));
  defs.append(clip);
  svg.append(defs);

  if (spec.title) svg.append(el("text", { x: M.left, y: 18, class: "chart-title" }, spec.title));

  // Grid and axes.
  const axis = el("g", { class: "axis" });
  for (const t of ticks(x0, x1)) {
    if (t < x0 || t > x1) continue;
    axis.append(el("line", { x1: px(t), x2: px(t), y1: M.top, y2: H - M.bottom, class: "grid" }));
    axis.append(el("text", { x: px(t), y: H - M.bottom + 18, "text-anchor": "middle" }, fmt(t, 2)));
  }
  const yTicks = spec.yTicks || ticks(y0, y1, 5).map((t) => ({ value: t, label: fmt(t, 3) }));
  for (const { value: t, label } of yTicks) {
    if (t < y0 || t > y1) continue;
    axis.append(el("line", { x1: M.left, x2: W - M.right, y1: py(t), y2: py(t), class: "grid" }));
    axis.append(el("text", { x: M.left - 8, y: py(t) + 4, "text-anchor": "end" }, label));
  }
  axis.append(el("rect", { x: M.left, y: M.top, width: W - M.left - M.right, height: H - M.top - M.bottom, class: "frame" }));
  if (spec.xLabel) axis.append(el("text", { x: (M.left + W - M.right) / 2, y: H - 12, "text-anchor": "middle", class: "label" }, spec.xLabel));
  if (spec.yLabel) axis.append(el("text", { x: 16, y: (M.top + H - M.bottom) / 2, "text-anchor": "middle", class: "label",
    transform: `rotate(-90 16 ${(M.top + H - M.bottom) / 2})` }, spec.yLabel));
  svg.append(axis);

  const body = el("g", { "clip-path": `url(#${clipId})` });
  for (const f of fits) {
    if (Array.isArray(f.lower) && Array.isArray(f.upper) && f.lower.length === f.x.length) {
      const upper = f.x.map((x, i) => `${px(x)},${py(f.upper[i])}`);
      const lower = f.x.map((x, i) => `${px(x)},${py(f.lower[i])}`).reverse();
      body.append(el("path", { d: `M${upper.join("L")}L${lower.join("L")}Z`, fill: f.color, "fill-opacity": 0.16,
        stroke: "none", class: "ci-band" }));
    }
  }
  for (const f of fits) {
    body.append(el("path", { d: "M" + f.x.map((x, i) => `${px(x)},${py(f.y[i])}`).join("L"),
      stroke: f.color, "stroke-width": 2.5, fill: "none", class: "fit-line" }));
  }
  for (const s of series) {
    const g = el("g", { class: "series" });
    for (const p of s.points) {
      if (Number.isFinite(p.x) && Number.isFinite(p.y)) g.append(marker(s.marker, px(p.x), py(p.y), s.color, p.title));
    }
    body.append(g);
  }
  svg.append(body);
  if (spec.emptyText && !xs.some(Number.isFinite)) {
    svg.append(el("text", { x: (M.left + W - M.right) / 2, y: (M.top + H - M.bottom) / 2, "text-anchor": "middle",
      class: "empty-text" }, spec.emptyText));
  }

  // Legend.
  const entries = [...series.map((s) => ({ name: s.name, color: s.color, marker: s.marker })),
    ...fits.filter((f) => f.name).map((f) => ({ name: f.name, color: f.color, line: true }))].filter((e) => e.name);
  // The legend sits in a row above the plot area, so it never hides a point.
  const legend = el("g", { class: "legend" });
  let lx = M.left + 8;
  const ly = M.top - 9;
  for (const e of entries) {
    if (e.line) legend.append(el("line", { x1: lx - 6, x2: lx + 8, y1: ly - 4, y2: ly - 4, stroke: e.color, "stroke-width": 2.5 }));
    else legend.append(marker(e.marker, lx, ly - 4, e.color, null, "legend-marker"));
    legend.append(el("text", { x: lx + 14, y: ly }, e.name));
    lx += 34 + 6.4 * e.name.length;
  }
  svg.append(legend);

  figure.append(svg);
  if (spec.notes && spec.notes.length) {
    const caption = document.createElement("figcaption");
    for (const line of spec.notes) {
      const div = document.createElement("div");
      div.textContent = line;
      caption.append(div);
    }
    figure.append(caption);
  }
  return svg;
}
