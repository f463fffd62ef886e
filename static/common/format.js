// The formatters the pages share.
//
// Braid words: signed generators, +i = σᵢ and -i = σᵢ⁻¹ (planners/topology/braids.py); the same
// notation as the server's server/presentation.py:word_text (the 3D view's labels).

const SUBSCRIPT_DIGITS = "₀₁₂₃₄₅₆₇₈₉";

function subscript(i) {
  return String(i).split("").map((d) => SUBSCRIPT_DIGITS[Number(d)]).join("");
}

/** One generator as text: +i -> "σᵢ", -i -> "σᵢ⁻¹" (g a nonzero integer). */
export function generatorText(g) {
  return `σ${subscript(Math.abs(g))}${g < 0 ? "⁻¹" : ""}`;
}

/** A braid word as text, generators separated by spaces; the identity (empty word) is "e". */
export function wordText(word) {
  if (!word.length) return "e";
  return word.map(generatorText).join(" ");
}
