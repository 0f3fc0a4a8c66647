// The operator token: asked for once, kept in localStorage; without it the GUI is read-only and says so.
// A token is "unverified" until the server accepts it (the /ws/control greeting, or a command that succeeds).
// The greeting names the token's role: a viewer's token (control closes with 4403) leaves the GUI read-only.
import { emit, on, state } from "./bus.js";
import { toast } from "./format.js";
import { wsUrl } from "./telemetry.js";
import { setClientWarning } from "./warnings.js";

const TOKEN_KEY = "airship-gs.token";
const ASKED_KEY = "airship-gs.token-asked";
const CLOSE_UNAUTHORIZED = 4401;   // /ws/control closes with it on a wrong token
const CLOSE_FORBIDDEN = 4403;      // ... and with this on a valid token without the operator role

let verdict = "unverified";   // of the stored token: "unverified", "accepted"; "refused" once dropped
let role = "";                // the stored token's role once the server has said it: viewer, operator, admin
let holder = "";              // ... and its name

export function getToken() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

function setToken(token) {
  if (token) localStorage.setItem(TOKEN_KEY, token);
  else localStorage.removeItem(TOKEN_KEY);
  localStorage.setItem(ASKED_KEY, "1");
  verdict = "unverified";
  role = holder = "";
  applyAccess();
  if (token) verifyToken();
}

/** Enable or disable every control that changes something, and show who the user is. */
export function applyAccess() {
  const viewer = role === "viewer";
  state.canWrite = Boolean(getToken()) && !viewer;
  state.role = role;
  const reason = state.canWrite ? null
    : viewer ? `read-only: ${holder}'s token has the viewer role, commands need the operator role`
      : "read-only: no operator token, commands are disabled (Token... to enter it)";
  document.body.classList.toggle("readonly", !state.canWrite);
  for (const el of document.querySelectorAll(".mutating")) {
    if (el.dataset.ownTitle === undefined) el.dataset.ownTitle = el.title;
    el.disabled = !state.canWrite;
    el.title = reason ?? el.dataset.ownTitle;   // a disabled control says why
  }
  const badge = document.getElementById("auth-status");
  const [text, cls, title] = viewer ? ["viewer", "warn", reason]
    : state.canWrite
      ? verdict === "accepted" ? [role || "operator", "ok", `commands are sent with ${holder || "the operator"}'s token (${role || "operator"} role)`]
        : ["operator (token not verified yet)", "warn", "the server has not confirmed the token yet"]
      : verdict === "refused" ? ["token refused", "bad", "the server refused the token: enter the right one (Token...)"]
        : ["read-only: no operator token", "warn", "viewing only; enter the operator token to send commands"];
  badge.textContent = text;
  badge.className = `badge ${cls}`;
  badge.title = title;
  setClientWarning("access", reason, true);
  emit("access", state.canWrite);
}

/** The server accepted the token (a command succeeded). */
export function tokenAccepted() {
  if (verdict === "accepted" || !getToken()) return;
  verdict = "accepted";
  applyAccess();
}

/** The server refused the token: say so, drop it, and ask again. */
export function tokenRejected(message) {
  setToken("");
  verdict = "refused";
  applyAccess();
  toast(`Operator token rejected (${message}); the GUI is read-only now.`, true);
  openDialog(`The server rejected the token: ${message}`);
}

/** Check the token without sending a command: /ws/control greets a valid one and closes on a wrong one. */
function verifyToken() {
  const token = getToken();
  const socket = new WebSocket(`${wsUrl("/ws/control")}?token=${encodeURIComponent(token)}`);
  socket.addEventListener("message", (e) => {
    socket.close();
    if (getToken() !== token) return;
    const hello = JSON.parse(e.data);
    role = hello.role || "operator";
    holder = hello.name || "";
    verdict = "accepted";
    applyAccess();
  });
  socket.addEventListener("close", (e) => {
    if (getToken() !== token) return;
    if (e.code === CLOSE_UNAUTHORIZED) tokenRejected(e.reason || "token refused");
    else if (e.code === CLOSE_FORBIDDEN) {
      role = "viewer";
      holder = (e.reason || "").split(" ")[0];
      verdict = "accepted";
      applyAccess();
    }
  });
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
  // check the stored token once the server answers (at load, and when it is back after a break)
  on("telemetry-link", (up) => { if (up && getToken() && verdict === "unverified") verifyToken(); });
}
