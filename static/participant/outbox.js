// The participant page's answer outbox (HTTP itself is static/common/http.js).
//
// Every answer gets a client-generated id and is written to localStorage *before* it is sent;
// it stays there until the server acknowledges it (a 200 with the committed answer). Sending is
// retried with exponential backoff and always with the same id, so the server stores each
// answer exactly once (the answers endpoint is idempotent on client_answer_id).

import { api, ApiError } from "../common/http.js";

/** A random RFC 4122 v4 UUID (crypto.randomUUID needs a secure context). */
export function uuid4() {
  if (globalThis.crypto && typeof crypto.randomUUID === "function") return crypto.randomUUID();
  const b = crypto.getRandomValues(new Uint8Array(16));
  b[6] = (b[6] & 0x0f) | 0x40;
  b[8] = (b[8] & 0x3f) | 0x80;
  const h = [...b].map((x) => x.toString(16).padStart(2, "0")).join("");
  return `${h.slice(0, 8)}-${h.slice(8, 12)}-${h.slice(12, 16)}-${h.slice(16, 20)}-${h.slice(20)}`;
}

function storageGet(key, fallback) {
  try {
    const raw = localStorage.getItem(key);
    return raw === null ? fallback : JSON.parse(raw);
  } catch {
    return fallback;
  }
}

function storageSet(key, value) {
  try {
    if (value === null || value === undefined) localStorage.removeItem(key);
    else localStorage.setItem(key, JSON.stringify(value));
  } catch {
    // Storage full or disabled: answers are still sent, only reload-safety is lost.
  }
}

/** Per-study persistent state: the session token and the answers not yet acknowledged. */
export class StudyStore {
  constructor(slug) {
    this.prefix = `socnav:${slug}:`;
  }
  get token() { return storageGet(this.prefix + "token", null); }
  set token(value) { storageSet(this.prefix + "token", value); }
  pending() { return storageGet(this.prefix + "pending", {}); }
  addPending(body) {
    const all = this.pending();
    all[body.client_answer_id] = body;
    storageSet(this.prefix + "pending", all);
  }
  removePending(id) {
    const all = this.pending();
    delete all[id];
    storageSet(this.prefix + "pending", Object.keys(all).length ? all : null);
  }
  /** Acknowledged answers' correctness by trial index (the server's state has only points). */
  outcomes() { return storageGet(this.prefix + "outcomes", {}); }
  setOutcome(trialIndex, correct) {
    const all = this.outcomes();
    all[trialIndex] = Boolean(correct);
    storageSet(this.prefix + "outcomes", all);
  }
  clear() {
    for (const key of ["token", "pending", "outcomes"]) storageSet(this.prefix + key, null);
  }
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** The HTTP status of a failed request, 0 for a network failure (no answer at all). */
const failedStatus = (error) => (error instanceof ApiError ? error.status : 0);

/** Worth retrying: no answer, a timeout, too many requests, or a server error. */
const isTransient = (status) => status === 0 || status === 408 || status === 429 || status >= 500;

/** Milliseconds before retry `attempt` (from 0): 0.5 s doubling up to 15 s, ±20 % jitter, and
 * never sooner than the server's Retry-After. */
function retryDelayMs(attempt, error) {
  const backoff = Math.min(15000, 500 * 2 ** attempt) * (0.8 + 0.4 * Math.random());
  return Math.max(backoff, (error.retryAfter || 0) * 1000);
}

/**
 * Send one stored answer until the server acknowledges it.
 *
 * Network failures, 5xx, 408 and 429 are retried with backoff (0.5 s doubling, at most 15 s,
 * honouring Retry-After) with the same client_answer_id. Resolves to the server's body, or to
 * `{conflict: true}` on 409 (that trial already has another answer). Other 4xx are permanent:
 * the answer is dropped from the outbox and the ApiError is thrown.
 * `onAttempt(attempt, error)` is called before each retry (for a "retrying…" message).
 */
export async function sendAnswer(store, token, body, onAttempt = () => {}) {
  for (let attempt = 0; ; attempt++) {
    try {
      const data = await api("/api/session/answers", { method: "POST", body, sessionToken: token });
      store.removePending(body.client_answer_id);
      return data;
    } catch (error) {
      const status = failedStatus(error);
      if (status === 409) {
        store.removePending(body.client_answer_id);
        return { conflict: true };
      }
      if (!isTransient(status)) {
        store.removePending(body.client_answer_id);
        throw error;
      }
      const wait = retryDelayMs(attempt, error);
      onAttempt(attempt + 1, error);
      await sleep(wait);
    }
  }
}

/** Send every answer left in the outbox (after a reload), in trial order. */
export async function flushPending(store, token, onAttempt, onAck = () => {}) {
  const pending = Object.values(store.pending()).sort((a, b) => a.trial_index - b.trial_index);
  for (const body of pending) onAck(await sendAnswer(store, token, body, onAttempt));
}

/**
 * Report that trial `trialIndex`'s first video frame was presented, until the server
 * acknowledges it. `presentationId` is one id per page load and trial (a retry resends it, so it
 * is counted once; a reload makes a new one, so the server counts the video shown again).
 * Transient failures are retried like answers; resolves to the server's body, or to
 * `{conflict: true}` on 409 (not the next unanswered trial); other 4xx resolve to
 * `{error}` — the report is bookkeeping, the participant sees nothing of it.
 */
export async function sendPresented(token, trialIndex, presentationId, presentedAtMs) {
  const body = { client_presentation_id: presentationId, client_presented_at: presentedAtMs };
  for (let attempt = 0; ; attempt++) {
    try {
      return await api(`/api/session/trials/${trialIndex}/presented`, { method: "POST", body, sessionToken: token });
    } catch (error) {
      const status = failedStatus(error);
      if (status === 409) return { conflict: true };
      if (!isTransient(status)) return { error };
      await sleep(retryDelayMs(attempt, error));
    }
  }
}
