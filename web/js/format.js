// Number formatting for readouts and tables, and small DOM helpers.

/** The element with this id. */
export const $ = (id) => document.getElementById(id);

/** `value` with `dp` decimals, or an en dash when it is blank (null, undefined, NaN). */
export function fmt(value, dp = 2) {
  if (value === null || value === undefined || value === "" || Number.isNaN(Number(value))) return "\u2013";
  return Number(value).toFixed(dp);
}

/** Seconds as m:ss or h:mm:ss. */
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "\u2013";
  const s = Math.round(seconds);
  const hh = Math.floor(s / 3600), mm = Math.floor((s % 3600) / 60), ss = s % 60;
  const two = (n) => String(n).padStart(2, "0");
  return hh ? `${hh}:${two(mm)}:${two(ss)}` : `${mm}:${two(ss)}`;
}

/** A finite number parsed from an input's text, or null when blank or not a number. */
export function parseNum(text) {
  if (text === null || text === undefined || String(text).trim() === "") return null;
  const v = Number(text);
  return Number.isFinite(v) ? v : null;
}

/** The number typed in `input`; a blank or invalid one marks the field and throws an error naming `label`. */
export function requiredNum(input, label) {
  const v = parseNum(input.value);
  input.classList.toggle("rejected", v === null);
  if (v === null) throw new Error(`${label}: enter a number (it is blank or invalid); nothing was sent`);
  return v;
}

/** Show a short message in the corner toast; `error` makes it red. */
let toastTimer = 0;
export function toast(message, error = false) {
  const el = document.getElementById("toast");
  if (!el) return;
  el.textContent = message;
  el.classList.toggle("error", error);
  el.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { el.hidden = true; }, error ? 8000 : 3500);
}
