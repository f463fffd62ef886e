// The one HTTP helper of the pages: JSON in and out, errors as ApiError, the CSRF header.
//
// Researcher pages: the session cookie is HttpOnly (the page never sees it); the CSRF token from
// login or GET /api/auth/me is held here, once per page like the cookie it pairs with
// (setCsrf), and sent as X-CSRF-Token on every state-changing request (anything but GET/HEAD).
// Participant pages never set it: they send their X-Session-Token instead (`sessionToken`).
// Retrying is the caller's business (the participant's answer outbox does it, with ApiError's
// `status` and `retryAfter`).

export const CSRF_HEADER = "X-CSRF-Token";
export const SESSION_TOKEN_HEADER = "X-Session-Token";

let csrfToken = null;

/** The CSRF token to send on state-changing requests from now on (null: none). */
export function setCsrf(token) { csrfToken = token || null; }

/** A non-2xx answer: `status`, the parsed `body`, its `detail` as text, and `retryAfter`
 * (seconds from the Retry-After header, 0 when absent). The message is "HTTP status: detail". */
export class ApiError extends Error {
  constructor(status, body, { retryAfter = 0 } = {}) {
    const raw = body && body.detail ? body.detail : body;
    const detail = typeof raw === "string" ? raw : JSON.stringify(raw);
    super(`HTTP ${status}: ${detail}`);
    this.name = "ApiError";
    this.status = status;
    this.body = body;
    this.detail = detail;
    this.retryAfter = retryAfter;
  }
}

/** What to show a person for an error: an ApiError's detail, otherwise the error's message. */
export function errorText(error) {
  if (error instanceof ApiError) return error.detail;
  return String((error && error.message) || error);
}

/**
 * Fetch JSON and resolve to the parsed body (null when empty; a non-JSON body becomes
 * `{detail: text}`). `body` is sent as JSON, or as is when it is a FormData (a file upload).
 * `sessionToken` is sent as X-Session-Token (participants). The CSRF token (setCsrf) goes on
 * every request but GET/HEAD, unless `csrf: false`.
 * Throws ApiError on a non-2xx answer and TypeError on a network failure.
 */
export async function api(path, { method = "GET", body, sessionToken, csrf = true } = {}) {
  const headers = { Accept: "application/json" };
  let payload;
  if (body instanceof FormData) payload = body;
  else if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    payload = JSON.stringify(body);
  }
  if (sessionToken) headers[SESSION_TOKEN_HEADER] = sessionToken;
  if (csrf && csrfToken && method !== "GET" && method !== "HEAD") headers[CSRF_HEADER] = csrfToken;
  const response = await fetch(path, {
    method,
    headers,
    body: payload,
    credentials: "same-origin",
    cache: "no-store",
  });
  const text = await response.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = { detail: text }; }
  }
  if (!response.ok) {
    throw new ApiError(response.status, data, { retryAfter: Number(response.headers.get("Retry-After")) || 0 });
  }
  return data;
}

/** The logged-in researcher (GET /api/auth/me: `{username, csrf_token, ...}`) with its CSRF
 * token set for the requests that follow, or null (and no token) when nobody is logged in.
 * Other errors are thrown. */
export async function currentResearcher() {
  try {
    const me = await api("/api/auth/me");
    setCsrf(me.csrf_token);
    return me;
  } catch (error) {
    if (!(error instanceof ApiError) || error.status !== 401) throw error;
    setCsrf(null);
    return null;
  }
}

/** Log a researcher in (POST /api/auth/login) and set the CSRF token it returns; resolves to
 * the researcher (`{username, csrf_token, ...}`). Throws ApiError (401 wrong password, 429 too
 * many attempts). */
export async function logIn(username, password) {
  const me = await api("/api/auth/login", { method: "POST", body: { username, password } });
  setCsrf(me.csrf_token);
  return me;
}
