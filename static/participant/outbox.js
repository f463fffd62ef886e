// The participant page's answer outbox (HTTP itself is static/common/http.js).
//
// Every answer gets a client-generated id and is written to localStorage *before* it is sent;
// it stays there until the server acknowledges it (a 200 with the committed answer). Sending is
// retried with exponential backoff and always with the same id, so the server stores each
// answer exactly once (the answers endpoint is idempotent on client_answer_id).
//
// Nothing vanishes: on 401 (the session token expired) the page's session is renewed (it
// re-enrols with the stored resume secret and Prolific ids) and the answer is resent; an answer
// the server refuses (409/422...) is reported to POST /api/session/quarantine, which the
// researcher sees, and kept in the store's `refused` list; it leaves `pending` only then.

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
  /** The secret the server gave at enrolment: with it this participant resumes anywhere. */
  get resumeSecret() { return storageGet(this.prefix + "resume", null); }
  set resumeSecret(value) { if (value) storageSet(this.prefix + "resume", value); }
  /** The Prolific ids enrolled with (so a reload without the query can still resume). */
  get prolific() { return storageGet(this.prefix + "prolific", {}); }
  set prolific(value) { storageSet(this.prefix + "prolific", value); }
  /** Answers the server refused, kept (and reported) instead of dropped. */
  refused() { return storageGet(this.prefix + "refused", []); }
  addRefused(entry) {
    const all = this.refused().filter((e) => e.body.client_answer_id !== entry.body.client_answer_id);
    all.push(entry);
    storageSet(this.prefix + "refused", all.slice(-200));
  }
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
  /** Forget the session (token and outcomes); pending and refused answers are kept. */
  clear() {
    for (const key of ["token", "outcomes"]) storageSet(this.prefix + key, null);
  }
  /** Forget everything of this study (after withdrawing: nothing of it is to be sent). */
  clearAll() {
    for (const key of ["token", "outcomes", "resume", "prolific", "pending", "refused"]) {
      storageSet(this.prefix + key, null);
    }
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
 * The page's participant session as the outbox uses it: `token` (current) and `renew()`, which
 * gets a new token when the old one is refused with 401 (re-enrolment with the stored resume
 * secret and Prolific ids; it throws when that is refused, e.g. 409) and resolves to it.
 * A plain token string is accepted too (no renewal: a 401 is then thrown).
 */
function asSession(session) {
  if (session && typeof session === "object") return session;
  return { token: session, renew: async () => { throw new ApiError(401, { detail: "session expired" }); } };
}

/** POST with the session's token: transient failures retried with backoff, a 401 renewed once
 * per attempt and resent; resolves to the body or throws the permanent ApiError. */
async function postWithSession(path, body, session, onAttempt) {
  for (let attempt = 0; ; attempt++) {
    try {
      return await api(path, { method: "POST", body, sessionToken: session.token });
    } catch (error) {
      const status = failedStatus(error);
      if (status === 401) {
        try {
          await session.renew();
        } catch (renewError) {
          // The server will not let this page resume (e.g. 409: another browser holds the
          // participant): not a verdict on what was being sent, which stays pending.
          if (renewError && typeof renewError === "object") renewError.renewal = true;
          throw renewError;
        }
        continue;
      }
      if (!isTransient(status)) throw error;
      onAttempt(attempt + 1, error);
      await sleep(retryDelayMs(attempt, error));
    }
  }
}

/**
 * Keep an answer the server refused: report it to the quarantine the researcher reads (retried
 * like answers), then move it from `pending` to the store's `refused` list. If even the report
 * is refused, the answer stays in `refused` locally (and the error is logged), never dropped.
 */
async function quarantine(store, session, body, error, onAttempt) {
  const report = {
    client_answer_id: String(body.client_answer_id).replace(/[^A-Za-z0-9_-]/g, "").slice(0, 64) || "unknown",
    status: error.status,
    detail: String(error.detail || "").slice(0, 2000),
    body,
  };
  let reported = false;
  try {
    await postWithSession("/api/session/quarantine", report, session, onAttempt);
    reported = true;
  } catch (reportError) {
    console.error("the refused answer could not be reported; it is kept in this browser", reportError);
  }
  store.addRefused({ body, status: error.status, detail: error.detail, reported });
  store.removePending(body.client_answer_id);
}

/**
 * Send one stored answer until the server acknowledges it.
 *
 * Network failures, 5xx, 408 and 429 are retried with backoff (0.5 s doubling, at most 15 s,
 * honouring Retry-After) with the same client_answer_id; a 401 renews the session
 * (`session.renew()`) and resends. Resolves to the server's body; on 409 (that trial already
 * has another answer) to `{conflict: true}`, on another refusal (422...) to
 * `{refused: true, status, detail}` — in both cases after the answer was reported to the
 * quarantine and kept (see `quarantine`). Throws only when the session cannot be renewed (the
 * answer then stays pending for the next page load).
 * `onAttempt(attempt, error)` is called before each retry (for a "retrying…" message).
 */
export async function sendAnswer(store, session, body, onAttempt = () => {}) {
  session = asSession(session);
  try {
    const data = await postWithSession("/api/session/answers", body, session, onAttempt);
    store.removePending(body.client_answer_id);
    return data;
  } catch (error) {
    const status = failedStatus(error);
    // Not a refusal of the answer (no answer at all, or the session could not be renewed):
    // it stays pending for the next page load.
    if (status === 0 || status === 401 || error.renewal) throw error;
    await quarantine(store, session, body, error, onAttempt);
    if (status === 409) return { conflict: true };
    return { refused: true, status, detail: error.detail };
  }
}

/** Send every answer left in the outbox (after a reload), in trial order. */
export async function flushPending(store, session, onAttempt, onAck = () => {}) {
  const pending = Object.values(store.pending()).sort((a, b) => a.trial_index - b.trial_index);
  for (const body of pending) onAck(await sendAnswer(store, session, body, onAttempt));
}

/**
 * Report that trial `trialIndex`'s first video frame was presented, until the server
 * acknowledges it. `presentationId` is one id per page load and trial (a retry resends it, so it
 * is counted once; a reload makes a new one, so the server counts the video shown again).
 * Transient failures are retried like answers; resolves to the server's body, or to
 * `{conflict: true}` on 409 (not the next unanswered trial); other 4xx resolve to
 * `{error}` — the report is bookkeeping, the participant sees nothing of it.
 */
export async function sendPresented(session, trialIndex, presentationId, presentedAtMs) {
  session = asSession(session);
  const body = { client_presentation_id: presentationId, client_presented_at: presentedAtMs };
  try {
    return await postWithSession(`/api/session/trials/${trialIndex}/presented`, body, session, () => {});
  } catch (error) {
    if (failedStatus(error) === 409) return { conflict: true };
    return { error };
  }
}

/**
 * Enrol (or resume) with retries: a 429 (the server is busy: too many people starting at once)
 * or a transient failure waits with backoff, honouring Retry-After, and tries again;
 * `onBusy(attempt, waitMs)` is called before each wait (for a "please wait" message). Resolves
 * to the server's body or throws the permanent ApiError (403 closed, 409 refused...).
 */
export async function enrolWithRetry(slug, body, onBusy = () => {}) {
  for (let attempt = 0; ; attempt++) {
    try {
      return await api(`/api/studies/${encodeURIComponent(slug)}/sessions`, { method: "POST", body });
    } catch (error) {
      if (!isTransient(failedStatus(error))) throw error;
      const wait = retryDelayMs(Math.min(attempt, 6), error);
      onBusy(attempt + 1, wait);
      await sleep(wait);
    }
  }
}
