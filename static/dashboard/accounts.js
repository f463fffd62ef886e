// Researcher accounts (#/accounts): the list, adding one, an owner's role / disable / password
// reset, and changing one's own password. Also the role of who is logged in: a viewer's page
// hides the controls that change something (roles.css; the server refuses them anyway).

import { $, node } from "../common/dom.js";
import { api } from "../common/http.js";
import { ask, clearFlash, flash, showError, when } from "./ui.js";

let me = null;

/**
 * Remember `researcher` ({username, role}; null: logged out) for the owner checks here, and make
 * the texts editor read-only for a viewer (the header's role and the body's data-role are set by
 * common/login.js's showResearcher).
 */
export function applyRole(researcher) {
  me = researcher;
  $("text-editor").readOnly = Boolean(researcher) && researcher.role === "viewer";
}

const isOwner = () => Boolean(me) && (me.role || "owner") === "owner";

async function patch(account, body, done) {
  try {
    await api(`/api/admin/accounts/${encodeURIComponent(account.username)}`, { method: "PATCH", body });
    clearFlash();
    flash(done);
    renderAccounts();
  } catch (error) {
    showError(error, $("accounts-error"));
  }
}

async function resetPassword(account) {
  const password = await ask({ title: `New password for ${account.username}`, confirmLabel: "Set password",
    text: "At least 10 characters. Their sessions end; tell them the new password by another channel." });
  if (password === null) return;
  try {
    await api(`/api/admin/accounts/${encodeURIComponent(account.username)}/password`, { method: "PUT", body: { password } });
    flash(`The password of ${account.username} was set; their sessions were ended.`);
  } catch (error) {
    showError(error, $("accounts-error"));
  }
}

function actions(account) {
  if (!isOwner()) return null;
  const other = account.role === "owner" ? "viewer" : "owner";
  return node("td", { class: "actions" },
    node("button", { type: "button", class: "role-toggle", onclick: () => patch(account, { role: other },
      `${account.username} is now ${other === "owner" ? "an owner" : "a viewer"}.`) }, `Make ${other}`),
    node("button", { type: "button", class: "disable-toggle", onclick: () => patch(account, { disabled: !account.disabled },
      `${account.username} is ${account.disabled ? "enabled" : "disabled"}.`) }, account.disabled ? "Enable" : "Disable"),
    account.you ? null : node("button", { type: "button", class: "reset-password link dark",
      onclick: () => resetPassword(account) }, "Reset password…"));
}

export async function renderAccounts() {
  $("accounts-error").hidden = true;
  let accounts;
  try {
    accounts = await api("/api/admin/accounts");
  } catch (error) {
    return showError(error, $("accounts-error"));
  }
  $("accounts-body").replaceChildren(...accounts.map((a) => node("tr", { dataset: { username: a.username } },
    node("td", {}, a.username, a.you ? node("span", { class: "muted" }, " (you)") : null),
    node("td", {}, a.role),
    node("td", {}, a.disabled ? `disabled ${when(a.disabled_at)}` : "active"),
    node("td", {}, when(a.created_at)),
    actions(a) || node("td"))));
}

$("account-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const f = event.target.elements;
  $("accounts-error").hidden = true;
  try {
    const made = await api("/api/admin/accounts", { method: "POST",
      body: { username: f.username.value.trim(), password: f.password.value, role: f.role.value } });
    event.target.reset();
    $("account-status").textContent = `added ${made.username} (${made.role})`;
    renderAccounts();
  } catch (error) {
    $("account-status").textContent = "";
    showError(error, $("accounts-error"));
  }
});

$("password-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const f = event.target.elements;
  $("password-error").hidden = true;
  try {
    await api("/api/auth/password", { method: "PUT",
      body: { current_password: f.current_password.value, new_password: f.new_password.value } });
    event.target.reset();
    $("password-status").textContent = "changed: your other sessions were ended";
  } catch (error) {
    $("password-status").textContent = "";
    showError(error, $("password-error"));
  }
});
