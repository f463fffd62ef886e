// Server errors as sentences a researcher can act on (never raw JSON).
//
// FastAPI answers invalid bodies with 422 and a list of {type, loc, msg, ctx}; refusals of the
// domain (409 a slug taken, 404 no such study...) with a string detail, already a sentence.
// sentence(error) turns either, or a network failure, into text.

import { ApiError } from "../common/http.js";

/** Field names of the request bodies, as the forms label them. */
const LABELS = {
  slug: "Slug", title: "Title", stimulus_count: "Stimuli", stimulus_seed: "Stimulus seed",
  completion_code: "Completion code", redirect_url: "Completion (redirect) URL",
  candidates: "Candidates", counterbalancing: "Counterbalancing", subset_count: "Subsets",
  catch_trials: "Attention checks", count: "Attention checks", reason: "Reason",
  min_accuracy: "Minimum accuracy", max_dropped_fraction: "Most dropped frames",
  max_rewatches: "Most re-watched videos", catch_max_failures: "Most failed attention checks",
  consent_md: "Consent text", instructions_md: "Instructions", debrief_md: "Debrief",
  markdown: "Text", withdrawal_policy: "Withdrawal policy", action: "Action",
  username: "Username", password: "Password", balance_planners: "Balance planners",
};

/** What a pattern asks for, in words (the patterns the server uses). */
const PATTERN_WORDS = {
  slug: "lower-case letters, digits, '-' and '_' only, starting with a letter or digit, at most 64 characters",
  completion_code: "letters, digits, '-' and '_' only, 1 to 64 characters",
  redirect_url: "a web address starting with http:// or https://",
};

function fieldOf(loc) {
  const parts = (loc || []).filter((p) => p !== "body" && p !== "query" && p !== "path");
  return parts.length ? String(parts[parts.length - 1]) : "";
}

function capitalise(text) { return text ? text[0].toUpperCase() + text.slice(1) : text; }

function withStop(text) { return /[.!?]$/.test(text) ? text : `${text}.`; }

/** One item of a 422 list as a sentence: "Slug: lower-case letters, ... only." */
export function validationSentence(item) {
  const field = fieldOf(item.loc);
  const label = LABELS[field] || capitalise(field.replace(/_/g, " ")) || "The request";
  const ctx = item.ctx || {};
  const type = item.type || "";
  let what;
  if (type === "missing") what = "is required";
  else if (type === "string_pattern_mismatch") what = `must be ${PATTERN_WORDS[field] || `of the form ${ctx.pattern}`}`;
  else if (type === "string_too_long") what = `must be at most ${ctx.max_length} characters`;
  else if (type === "string_too_short") what = ctx.min_length === 1 ? "must not be empty" : `must be at least ${ctx.min_length} characters`;
  else if (type === "greater_than_equal") what = `must be at least ${ctx.ge}`;
  else if (type === "greater_than") what = `must be more than ${ctx.gt}`;
  else if (type === "less_than_equal") what = `must be at most ${ctx.le}`;
  else if (type === "less_than") what = `must be less than ${ctx.lt}`;
  else if (type === "multiple_of") what = `must be a multiple of ${ctx.multiple_of}`;
  else if (type.startsWith("int")) what = "must be a whole number";
  else if (type.startsWith("float")) what = "must be a number";
  else if (type.startsWith("bool")) what = "must be yes or no";
  else if (type === "literal_error" || type === "enum") what = `must be one of ${ctx.expected}`;
  else if (type === "extra_forbidden") what = "is not a field this form sends (reload the page)";
  else what = `: ${String(item.msg || "is not valid").replace(/^Value error, /, "")}`;
  return withStop(what.startsWith(":") ? `${label}${what}` : `${label} ${what}`);
}

const STATUS_WORDS = {
  400: "The server could not read the request.",
  401: "You are logged out: log in again.",
  403: "The page's security token is missing or stale: reload the page and try again.",
  404: "Not found: it may have been deleted meanwhile.",
  405: "The server does not offer this action.",
  413: "What was sent is too large.",
  429: "Too many requests: wait a moment and try again.",
  500: "The server failed; the reason is in its log.",
  502: "The server is unreachable behind its proxy.",
  503: "The server cannot do this right now; try again in a moment.",
};

/** Any error (ApiError, network failure, other) as one or more sentences. */
export function sentence(error) {
  if (error instanceof ApiError) {
    const body = error.body || {};
    const detail = body.detail;
    if (Array.isArray(detail) && detail.length) return detail.map(validationSentence).join(" ");
    if (typeof detail === "string" && detail && !detail.trim().startsWith("<")) {
      return withStop(capitalise(detail));
    }
    return STATUS_WORDS[error.status] || `The server refused this (HTTP ${error.status}).`;
  }
  if (error instanceof TypeError) return "The server does not answer: is it running, and is the network up?";
  return withStop(String((error && error.message) || error));
}
