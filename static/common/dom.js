// The one DOM helper of the pages.

/** The element with this id (null when there is none). */
export const $ = (id) => document.getElementById(id);

/**
 * A new element: `node("td", {class: "num"}, "3")`.
 * Attributes: `class` sets className, `dataset` an object of data-* values, `on<event>` a
 * listener; `true` sets an empty attribute, and false/null/undefined leave it out. Children are
 * nodes or text (null and undefined are skipped).
 */
export function node(tag, attrs = {}, ...children) {
  const n = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") n.className = v;
    else if (k === "dataset") Object.assign(n.dataset, v);
    else if (k.startsWith("on")) n.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) n.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children) if (c !== null && c !== undefined) n.append(c instanceof Node ? c : String(c));
  return n;
}
