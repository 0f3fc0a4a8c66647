// The GUI's shared state and a tiny publish/subscribe bus between the panels.

const listeners = new Map();

/** Subscribe `fn` to `topic`; returns the unsubscribe function. */
export function on(topic, fn) {
  if (!listeners.has(topic)) listeners.set(topic, new Set());
  listeners.get(topic).add(fn);
  return () => listeners.get(topic).delete(fn);
}

/** Call every subscriber of `topic` with `value`; one failing panel does not stop the others. */
export function emit(topic, value) {
  for (const fn of listeners.get(topic) ?? []) {
    try { fn(value); } catch (err) { console.warn(`panel failed on ${topic}:`, err); }
  }
}

/** State every panel may read: the newest sample, the session, the mission shown, the operator. */
export const state = {
  latest: null,          // newest telemetry sample (flight-log field names)
  latestAt: 0,           // performance.now() when it arrived
  session: null,         // GET /api/session
  mission: null,         // mission being edited: {id, name, waypoints: [[N,E,D]...], guidance, ...}
  flown: null,           // mission the running flight flies (same shape), or null
  canWrite: false,       // operator token present
};
