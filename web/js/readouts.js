// Live readouts (attitude, height, speed, GPS, batteries) and the thrusters' top view.
import { fmt } from "./format.js";

/** Fill every `[data-r]` cell of `root` from `sample`. */
export function renderReadouts(root, sample) {
  for (const cell of root.querySelectorAll("[data-r]")) {
    const value = sample?.[cell.dataset.r];
    const unit = cell.dataset.unit ? ` ${cell.dataset.unit}` : "";
    const text = fmt(value, Number(cell.dataset.dp ?? 2));
    cell.textContent = text === "\u2013" ? text : text + unit;
  }
  const loop = root.querySelector("#yaw-loop");
  if (loop) loop.textContent = yawLoop(sample) ?? "\u2013";
}

/** Which yaw loop the LLC runs: "yaw rate" while the sample carries a yaw-rate setpoint, "yaw hold" with a yaw setpoint. */
export function yawLoop(sample) {
  if (Number.isFinite(sample?.yaw_rate_d_dps)) return "yaw rate";
  return Number.isFinite(sample?.yaw_d_deg) ? "yaw hold" : null;
}

/** Thruster positions in the body frame, m (x nose, y right), mk2-parameters.md Table 4-3. */
const THRUSTER_XY = { 1: [1.172, 0.994], 2: [-1.025, 0.977], 3: [-1.025, -0.977], 4: [1.172, -0.994] };
const HULL_LENGTH = 4.8;
const HULL_DIAMETER = 1.5;

/**
 * Draw the airship from above, nose up: each thruster's thrust as a filled gauge (actual) with a tick
 * (commanded), and its horizontal component T*sin(alpha) as an arrow (alpha = 0 pushes up, +90 forward).
 */
export function drawThrusters(canvas, sample, thrustMax = 10) {
  const dpr = window.devicePixelRatio || 1;
  if (!canvas.cssSize?.[0]) canvas.cssSize = [canvas.clientWidth, canvas.clientHeight];   // its CSS size is fixed
  const [w, h] = canvas.cssSize;
  if (!w || !h) return;   // not on screen yet
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr); }
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  const scale = (h - 30) / (HULL_LENGTH + 0.6);
  const cy = h / 2 + 6;
  const cx = w / 2;
  const toPx = ([x, y]) => [cx + y * scale, cy - x * scale];

  g.fillStyle = "#e9eef3"; g.strokeStyle = "#9aa8b5"; g.lineWidth = 1.5;
  g.beginPath(); g.ellipse(cx, cy, (HULL_DIAMETER / 2) * scale, (HULL_LENGTH / 2) * scale, 0, 0, 2 * Math.PI);
  g.fill(); g.stroke();
  g.fillStyle = "#5d6d7e"; g.font = "11px system-ui"; g.textAlign = "center";
  g.fillText("nose \u2191", cx, 11);

  for (const i of [1, 2, 3, 4]) {
    const [px, py] = toPx(THRUSTER_XY[i]);
    const thrust = sample?.[`thrust${i}_n`], cmd = sample?.[`thrust${i}_cmd_n`];
    const servo = sample?.[`servo${i}_deg`], servoCmd = sample?.[`servo${i}_cmd_deg`];
    const frac = Math.min(1, Math.max(0, (thrust ?? 0) / thrustMax));
    const r = 20;
    g.fillStyle = "#fff"; g.strokeStyle = "#17202a"; g.lineWidth = 1.5;
    g.beginPath(); g.arc(px, py, r, 0, 2 * Math.PI); g.fill(); g.stroke();
    g.fillStyle = frac >= 0.999 ? "#c62828" : "#1f6feb";
    g.beginPath(); g.moveTo(px, py); g.arc(px, py, r - 3, -Math.PI / 2, -Math.PI / 2 + 2 * Math.PI * frac); g.closePath(); g.fill();
    if (cmd !== null && cmd !== undefined) {
      const a = -Math.PI / 2 + 2 * Math.PI * Math.min(1, Math.max(0, cmd / thrustMax));
      g.strokeStyle = "#b58100"; g.lineWidth = 3;
      g.beginPath(); g.moveTo(px + (r - 6) * Math.cos(a), py + (r - 6) * Math.sin(a));
      g.lineTo(px + (r + 4) * Math.cos(a), py + (r + 4) * Math.sin(a)); g.stroke();
    }
    if (thrust && servo !== null && servo !== undefined) {
      const fwd = thrust * Math.sin((servo * Math.PI) / 180);
      const len = (fwd / thrustMax) * 3 * r;
      g.strokeStyle = "#1a7f37"; g.fillStyle = "#1a7f37"; g.lineWidth = 3;
      g.beginPath(); g.moveTo(px, py); g.lineTo(px, py - len); g.stroke();
      if (Math.abs(len) > 4) {
        const dir = Math.sign(len);
        g.beginPath(); g.moveTo(px - 5, py - len + 6 * dir); g.lineTo(px + 5, py - len + 6 * dir); g.lineTo(px, py - len); g.fill();
      }
    }
    // labels outward: above the front thrusters, below the rear ones
    const out = THRUSTER_XY[i][0] > 0 ? -1 : 1;
    const y0 = py + out * (r + 10) + (out > 0 ? 4 : -38);
    g.textAlign = "center";
    g.fillStyle = "#17202a"; g.font = "600 12px system-ui";
    g.fillText(`T${i} ${fmt(thrust, 2)} N`, px, y0);
    g.fillText(`\u03b1 ${fmt(servo, 0)}\u00b0`, px, y0 + 13);
    g.font = "11px system-ui"; g.fillStyle = "#5d6d7e";
    g.fillText(`cmd ${fmt(cmd, 2)} N ${fmt(servoCmd, 0)}\u00b0`, px, y0 + 26);
  }
}
