// The researcher login of the researcher pages (the dashboard, the interaction sessions' page):
// the header's "who is logged in" and the login form. Each page's HTML has `#who` (hidden when
// nobody is), `#who-name`, and a `#login-form` with `#login-username`, `#login-password` and
// `#login-error`.

import { $ } from "./dom.js";
import { currentResearcher, errorText, logIn } from "./http.js";

/**
 * Show the researcher `me` (`{username, role, ...}`) in the header, or hide it for null. The
 * body's `data-role` says the role, so `dashboard/roles.css` hides from a viewer the controls the
 * server would refuse, and `#who-role` names a viewer's account as read-only.
 */
export function showResearcher(me) {
  const role = me ? me.role || "owner" : "";
  $("who").hidden = !me;
  if (me) $("who-name").textContent = me.username;
  document.body.dataset.role = role;
  $("who-role").textContent = role === "viewer" ? "viewer (read-only)" : "";
}

/** The logged-in researcher (null: nobody), shown in the header. */
export async function loadResearcher() {
  const me = await currentResearcher();
  showResearcher(me);
  return me;
}

/**
 * Log in from `#login-form` on submit: the stale error hidden, then on success the password
 * cleared and `onLoggedIn(me)` called; on failure `#login-error` shows `errorMessage(error)`
 * (default: the server's detail).
 */
export function wireLoginForm(onLoggedIn, { errorMessage = errorText } = {}) {
  $("login-form").addEventListener("submit", async (event) => {
    event.preventDefault();
    const err = $("login-error");
    err.hidden = true;
    let me;
    try {
      me = await logIn($("login-username").value, $("login-password").value);
    } catch (error) {
      err.textContent = errorMessage(error);
      err.hidden = false;
      return;
    }
    $("login-password").value = "";
    showResearcher(me);
    onLoggedIn(me);
  });
}
