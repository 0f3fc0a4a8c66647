// The operator token: asked for once, kept in localStorage; without it the GUI is read-only and says so.
import { emit, state } from "./bus.js";
import { toast } from "./format.js";
import { setClientWarning } from "./warnings.js";

const TOKEN_KEY = "airship-gs.token";
const ASKED_KEY = "airship-gs.token-asked";

export function getToken() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

function setToken(token) {
  if (token) localStorage.setItem(TOKEN_KEY, token);
  else localStorage.removeItem(TOKEN_KEY);
  localStorage.setItem(ASKED_KEY, "1");
  applyAccess();
}

/** Enable or disable every control that changes something, and show who the user is. */
export function applyAccess() {
  state.canWrite = Boolean(getToken());
  document.body.classList.toggle("readonly", !state.canWrite);
  for (const el of document.querySelectorAll(".mutating")) el.disabled = !state.canWrite;
  const badge = document.getElementById("auth-status");
  badge.textContent = state.canWrite ? "operator" : "read-only: no operator token";
  badge.className = `badge ${state.canWrite ? "ok" : "warn"}`;
  badge.title = state.canWrite ? "commands are sent with the operator token"
    : "viewing only; enter the operator token to send commands";
  setClientWarning("access", state.canWrite ? null : "read-only: no operator token, commands are disabled (Token... to enter it)", true);
  emit("access", state.canWrite);
}

/** The server refused the token: say so, drop it, and ask again. */
export function tokenRejected(message) {
  setToken("");
  toast(`Operator token rejected (${message}); the GUI is read-only now.`, true);
  openDialog(`The server rejected the token: ${message}`);
}

function openDialog(error = "") {
  const dialog = document.getElementById("token-dialog");
  document.getElementById("token-error").textContent = error;
  document.getElementById("token-input").value = "";
  if (!dialog.open) dialog.showModal();
}

/** Wire the token dialog; ask once on the first visit. */
export function initAuth() {
  const dialog = document.getElementById("token-dialog");
  dialog.addEventListener("close", () => {
    const choice = dialog.returnValue;
    if (choice === "save") {
      const token = document.getElementById("token-input").value.trim();
      setToken(token);
      if (token) toast("Operator token saved in this browser.");
    } else if (choice === "forget") {
      setToken("");
    } else {
      localStorage.setItem(ASKED_KEY, "1");
    }
  });
  document.getElementById("btn-token").addEventListener("click", () => openDialog());
  applyAccess();
  if (!getToken() && !localStorage.getItem(ASKED_KEY)) openDialog();
}
