"""The validation cases of shared/spec/validation-cases.md (V1-V10) and the LLC step of sec 3.2.1.

One definition per case, used by tests/validation and by `airship-gs validate`: the scenario
document(s) it flies (scenario-format.md), how its figure is read out of the simulated log (the
way the thesis read it out of the flight log), and the thesis' figure with the band the
simulated one must land in. `run_case("V2")` flies a case and returns its `Outcome`: the
checks (value and band), notes (figures reported beside the thesis' without a band) and logs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flight.scenario_run import run
from sim.dynamics import P_KN, apparent_mass_matrix, build_model
from sim.forces import munk_moment
from sim.params import Params, load_params
from sim.trim import hover_trim, thrust_fields
from telemetry.columns import NUMERIC_COLUMNS
from telemetry.scenario import parse_scenario

THRUSTERS = (1, 2, 3, 4)
TABLE_3_2 = [[0, 0, -4], [0, 40, -6], [40, 40, -3], [40, 0, -5], [0, 0, -4]]
"""Table 3-2: the waypoints [N, E, D] m of the guidance simulations (sec 3.3.1.1, 3.3.2.5)."""


# ----- the simulated log ------------------------------------------------------------------------
class FlightLog:
    """A simulated flight log: each numeric flight-log column as an array, the modes, the params."""

    def __init__(self, columns: Mapping[str, np.ndarray], modes: Sequence[str],
                 params: Params | None = None, document: Mapping[str, Any] | None = None) -> None:
        self.columns = dict(columns)
        self.modes = np.asarray(modes)
        self.params = params
        self.document = document  # the scenario document flown

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def t(self) -> np.ndarray:
        return self.columns["t_s"]

    def between(self, t0: float, t1: float) -> np.ndarray:
        """Mask of the samples with t0 <= t <= t1."""
        return (self.t >= t0 - 1e-9) & (self.t <= t1 + 1e-9)

    def mean(self, name: str, t0: float, t1: float) -> float:
        return float(np.mean(self[name][self.between(t0, t1)]))


def fly(document: Mapping[str, Any]) -> FlightLog:
    """Fly a scenario document headless (as `airship-gs simulate` does) and return its log."""
    values, modes, flight = run(parse_scenario(document))
    return FlightLog({name: values[:, j] for j, name in enumerate(NUMERIC_COLUMNS)}, modes,
                     flight.params, document)


# ----- scenario building blocks -----------------------------------------------------------------
def hover_setpoints(height_m: float) -> dict[str, float]:
    """Level, heading north, zero forward speed at `height_m`."""
    return {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0, "u_mps": 0, "height_m": height_m}


def closed_loop(at_s: float, **setpoints: float) -> dict[str, Any]:
    return {"at_s": at_s, "mode": "closed_loop", "setpoints": setpoints}


def hover_scenario(name: str, duration_s: float, height_m: float, preset: str = "mk2",
                   later: Sequence[dict[str, Any]] = (), **extra: Any) -> dict[str, Any]:
    """Start at `height_m` and hover there under the LLC, then the `later` phases (starting in
    the hover rather than climbing to it leaves the thesis' averaging windows settled)."""
    return {"name": name, "duration_s": duration_s, "preset": preset,
            "initial": {"height_m": height_m}, **extra,
            "phases": [closed_loop(0, **hover_setpoints(height_m)), *later]}


# ----- reading the log: thruster forces and moments -----------------------------------------------
def thruster_columns(log: FlightLog, commanded: bool) -> tuple[np.ndarray, np.ndarray]:
    """Thrust [N] and servo angle [rad] of each thruster, (n, 4): actual or commanded."""
    t_suffix, a_suffix = ("_cmd_n", "_cmd_deg") if commanded else ("_n", "_deg")
    thrust = np.stack([log[f"thrust{i}{t_suffix}"] for i in THRUSTERS], axis=1)
    servo = np.radians(np.stack([log[f"servo{i}{a_suffix}"] for i in THRUSTERS], axis=1))
    return thrust, servo


def thrust_components(thrust: np.ndarray, servo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward T_x, upward T_z) of each thruster, T [sin(alpha), cos(alpha)] (eq 2.2)."""
    return thrust * np.sin(servo), thrust * np.cos(servo)


def implied_cg(up_n: np.ndarray, positions: np.ndarray, mass: float, g: float) -> tuple[float, float]:
    """(x_cg, y_cg) from the mean upward thrust of each thruster in a level hover, eq 4.4:
    r'_CG = sum(r_i T_z,i) / (m g)."""
    return (float(positions[:, 0] @ up_n / (mass * g)), float(positions[:, 1] @ up_n / (mass * g)))


def differential_yaw_moment(forward_n: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Yaw moment of the thrusters' forward components about the CB, eq 2.40 with its sign
    fixed (mk2-parameters.md): sum(r_x,i T_y,i - r_y,i T_x,i) = -sum(r_y,i T_x,i)."""
    return -(forward_n @ positions[:, 1])


def reaction_yaw_torque(thrust: np.ndarray, servo: np.ndarray, k_q: float) -> np.ndarray:
    """Yaw component of the thrusters' aerodynamic reaction torques, eq 2.33 and 2.37:
    sum(k_Q T_i cos(alpha_i)) (positive: clockwise seen from above)."""
    return k_q * np.sum(thrust * np.cos(servo), axis=1)


def damping_slope(r_rps: np.ndarray, m_z: np.ndarray) -> float:
    """k_omega as the least-squares slope of M_z against r^2 through (0, 0), eq 2.41 (Fig 4-32)."""
    x = np.asarray(r_rps) ** 2
    return float(x @ np.asarray(m_z) / (x @ x))


def munk_moment_eq_4_12(m11: float, m22: float, u: np.ndarray, v: np.ndarray,
                        w: np.ndarray) -> np.ndarray:
    """The Munk moment in still air, eq 4.12: (m22 - m11) [0, u w, -u v], (n, 3) [N m]."""
    return (m22 - m11) * np.stack([np.zeros_like(u), u * w, -u * v], axis=1)


def terminal_descent_rate(params: Params) -> float:
    """Terminal broadside descent rate from the force balance of the drop test, eq 4.5-4.6:
    h_a g = 1/2 rho w^2 A_p C_d."""
    return math.sqrt(2.0 * params.heaviness * params.g / (params.rho * params.A_p * params.C_d))


def kinetic_energy(log: FlightLog) -> np.ndarray:
    """1/2 nu^T M_a nu of every sample: the body and its added mass (eq 2.4, case V1)."""
    nu = np.stack([log["u_mps"], log["v_mps"], log["w_mps"],
                   *(np.radians(log[c]) for c in ("p_dps", "q_dps", "r_dps"))], axis=1)
    return 0.5 * np.einsum("ni,ij,nj->n", nu, apparent_mass_matrix(log.params), nu)


# ----- reading the log: step responses and attitude ---------------------------------------------
def angle_difference_deg(a: np.ndarray, b: np.ndarray | float) -> np.ndarray:
    """a - b wrapped to [-180, 180) deg."""
    return (np.asarray(a) - b + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class StepResponse:
    """Settling time (into +-band of the step), overshoot (fraction of the step), final error."""

    settling_s: float
    overshoot: float
    final_error: float


def step_response(t: np.ndarray, y: np.ndarray, t_step: float, y0: float, y1: float,
                  hold_s: float, band: float = 0.05) -> StepResponse:
    """The response to a setpoint step y0 -> y1 at t_step, held for hold_s; the final error is
    the mean error over the last third of the hold, the settling time NaN if still outside the
    band at the end."""
    after = (t >= t_step) & (t <= t_step + hold_s)
    tt, error = t[after], y[after] - y1
    size = y1 - y0
    outside = np.abs(error) > band * abs(size)
    if outside[-1]:  # not settled by the end of the hold
        settling = math.nan
    else:
        settling = float(tt[np.nonzero(outside)[0][-1] + 1] - t_step) if outside.any() else 0.0
    overshoot = max(float(np.max(error * np.sign(size))), 0.0) / abs(size)
    final = float(np.mean(error[tt >= t_step + hold_s * 2 / 3]))
    return StepResponse(settling, overshoot, final)


def oscillation(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(peak-to-peak amplitude, mean period from the crossings of the mean) of a signal."""
    centred = y - np.mean(y)
    crossings = t[1:][np.diff(np.signbit(centred))]
    period = 2.0 * float(np.mean(np.diff(crossings))) if crossings.size >= 3 else math.nan
    return float(np.ptp(y)), period


# ----- reading the log: waylines --------------------------------------------------------------------
def along_track(north: np.ndarray, east: np.ndarray, w0: Sequence[float],
                w1: Sequence[float]) -> np.ndarray:
    """Horizontal distance along the wayline w0 -> w1 from w0 [m] (negative before w0)."""
    d = np.array(w1[:2], dtype=float) - np.array(w0[:2], dtype=float)
    return ((north - w0[0]) * d[0] + (east - w0[1]) * d[1]) / np.linalg.norm(d)


def distance_from_path(north: np.ndarray, east: np.ndarray,
                       waypoints: Sequence[Sequence[float]]) -> np.ndarray:
    """Horizontal distance from the drawn path (the waylines as a polyline in the NE plane) [m]."""
    p = np.stack([north, east], axis=1)
    best = np.full(p.shape[0], np.inf)
    for w0, w1 in zip(waypoints[:-1], waypoints[1:]):
        a, d = np.array(w0[:2], dtype=float), np.array(w1[:2], dtype=float) - np.array(w0[:2])
        s = np.clip((p - a) @ d / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + s[:, None] * d), axis=1))
    return best


def wayline_active(log: FlightLog, target: int) -> np.ndarray:
    """Samples flying the wayline that ends at waypoint `target` (before the mission ends)."""
    return (log["wp_index"] == target) & ~np.isnan(log["xtrack_m"])


def settled_on_wayline(log: FlightLog, target: int, fraction: float = 1.0 / 3.0) -> np.ndarray:
    """The last `fraction` of the samples flying the wayline to waypoint `target`."""
    index = np.nonzero(wayline_active(log, target))[0]
    mask = np.zeros(log.t.size, dtype=bool)
    mask[index[int(len(index) * (1.0 - fraction)):]] = True
    return mask


def mission_end_time(log: FlightLog) -> float:
    """Time of the first waypoint-mode sample after the last waypoint (NaN: not completed)."""
    done = np.nonzero((log.modes == "waypoint") & np.isnan(log["xtrack_m"]))[0]
    return float(log.t[done[0]]) if done.size else math.nan


def turn_overshoots(log: FlightLog, waypoints: Sequence[Sequence[float]],
                    reach_m: float = 20.0) -> list[float]:
    """Per turn (waypoints 1 .. n-2): the largest horizontal distance from the drawn path over
    the first `reach_m` of the wayline after it, the cross-track overshoot of Fig 3-9 and 3-20."""
    distance = distance_from_path(log["north_m"], log["east_m"], waypoints)
    out = []
    for k in range(1, len(waypoints) - 1):
        along = along_track(log["north_m"], log["east_m"], waypoints[k], waypoints[k + 1])
        near = wayline_active(log, k + 1) & (along <= reach_m)
        out.append(float(distance[near].max()) if near.any() else math.nan)
    return out


# ----- checks and outcomes ------------------------------------------------------------------------
@dataclass(frozen=True)
class Check:
    """One simulated figure against its band [lo, hi] (a NaN figure fails)."""

    name: str
    value: float
    lo: float = -math.inf
    hi: float = math.inf
    unit: str = ""

    @property
    def passed(self) -> bool:
        return bool(self.lo <= self.value <= self.hi)

    def describe(self) -> str:
        if math.isinf(self.lo):
            band = f"<= {self.hi:g}"
        elif math.isinf(self.hi):
            band = f">= {self.lo:g}"
        else:
            band = f"{self.lo:g} .. {self.hi:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.name}: {self.value:.4g}{unit} (band {band}{unit}): {'pass' if self.passed else 'FAIL'}"


@dataclass
class Outcome:
    """A flown case: the simulated figure (one line), its checks, notes and logs."""

    simulated: str
    checks: list[Check]
    logs: dict[str, FlightLog]
    notes: list[str] = field(default_factory=list)
    waypoints: Sequence[Sequence[float]] | None = None

    @property
    def passed(self) -> bool:
        return all(check.passed for check in self.checks)

    def failures(self) -> list[str]:
        return [check.describe() for check in self.checks if not check.passed]


@dataclass(frozen=True)
class Case:
    """A validation case: what the thesis measured, and how to fly and read it here."""

    id: str
    title: str
    section: str
    thesis: str
    fly: Callable[[], Outcome]
    panels: tuple[str, ...]


# ----- V1 ideal fluid ---------------------------------------------------------------------------------
IDEAL_FLUID = {"C_d": 0.0, "C_A0": 0.0, "k_omega": 0.0, "g": 0.0}
V1_SECONDS = 60.0


def ideal_fluid_energy_drift(initial: Mapping[str, float], seconds: float = V1_SECONDS) -> float:
    """V1: largest relative change of body + added-mass kinetic energy over `seconds` with no
    drag, damping, thrust, gravity or wind, from the initial velocities and rates `initial`
    (u_mps, v_mps, w_mps, p_dps, q_dps, r_dps)."""
    log = fly({"name": "V1 ideal fluid", "duration_s": seconds, "params": IDEAL_FLUID,
               "initial": {"height_m": 5000.0, **initial},
               "phases": [{"at_s": 0, "mode": "manual", "thrust_n": [0] * 4, "servo_deg": [0] * 4}]})
    energy = kinetic_energy(log)
    return float(np.max(np.abs(energy - energy[0])) / max(energy[0], 1e-9))


def v1(draws: int = 4, seed: int = 1) -> Outcome:
    rng = np.random.default_rng(seed)
    drifts = []
    for _ in range(draws):
        u, v, w = rng.uniform(-1.5, 1.5, 3)
        p, q, r = np.degrees(rng.uniform(-0.6, 0.6, 3))
        drifts.append(ideal_fluid_energy_drift({"u_mps": u, "v_mps": v, "w_mps": w,
                                                "p_dps": p, "q_dps": q, "r_dps": r}))
    worst = max(drifts)
    return Outcome(f"largest relative energy change {worst:.1e} over {V1_SECONDS:g} s ({draws} "
                   "random initial states)",
                   [Check("relative kinetic energy change", worst, hi=1e-6)], {})


# ----- V2 heaviness and CG ----------------------------------------------------------------------------
V2_SCENARIO = hover_scenario("V2 hover at 4 m (sec 4.2.2)", 25.0, 4.0, preset="flight-2012-04-15")
V2_WINDOW = (10.0, 25.0)


def v2() -> Outcome:
    log = fly(V2_SCENARIO)
    p = log.params
    _, up = thrust_components(*thruster_columns(log, commanded=True))
    mean_up = up[log.between(*V2_WINDOW)].mean(axis=0)
    total = float(mean_up.sum())
    x_cg, y_cg = implied_cg(mean_up, p.positions, p.mass, p.g)
    notes = [f"heaviness from the thrust T_z/g = {total / p.g:.3f} kg (configured "
             f"{p.heaviness:.3f} kg; thesis 0.704 kg)",
             "per-thruster T_z = " + ", ".join(f"{x:.3f}" for x in mean_up) + " N (thesis 1.802, "
             "1.323, 1.651, 2.134 N)",
             f"implied y_cg = {y_cg:.4f} m (thesis -0.009 m); mean roll "
             f"{log.mean('roll_deg', *V2_WINDOW):.2f} deg, pitch "
             f"{log.mean('pitch_deg', *V2_WINDOW):.2f} deg (thesis -0.77, -0.25 deg)"]
    return Outcome(f"T_z = {total:.2f} N, x_cg = {x_cg:.4f} m (configured {p.r_cg[0]:.4f} m)",
                   [Check("total upward thrust, mean 10-25 s", total, 6.5, 7.3, "N"),
                    Check("implied x_cg minus configured x_cg", x_cg - p.r_cg[0], -0.005, 0.005, "m")],
                   {"hover": log}, notes)


# ----- V3 drop test -----------------------------------------------------------------------------------
V3_BAND = (1.75 - 0.1, 1.86 + 0.1)
V3_RELEASE_S = 50.0
V3_READ_S = (5.0, 8.0)  # after release: early in the steady fall, before the pitch oscillation grows
V3_SCENARIO = {
    "name": "V3 drop test from 12 m (sec 4.2.3)", "duration_s": 62.0, "seed": 1,
    "preset": "flight-2012-04-12", "initial": {"height_m": 0.5},
    "phases": [closed_loop(0, **hover_setpoints(12.0)),
               {"at_s": V3_RELEASE_S, "mode": "manual", "thrust_n": [0] * 4, "servo_deg": [0] * 4}],
}


def early_fall_rate(log: FlightLog, release_s: float) -> float:
    """Mean downward velocity 5-8 s after the thrusters stop (about 3.5 lag time constants in)."""
    return log.mean("vd_mps", release_s + V3_READ_S[0], release_s + V3_READ_S[1])


def v3() -> Outcome:
    log = fly(V3_SCENARIO)
    rate = early_fall_rate(log, V3_RELEASE_S)
    theory = terminal_descent_rate(log.params)
    landed = np.nonzero((log.t > V3_RELEASE_S) & (log["height_m"] <= 1e-6))[0]
    ground_s = float(log.t[landed[0]]) if landed.size else math.nan
    fall = log.between(V3_RELEASE_S + 2.0, ground_s if math.isfinite(ground_s) else log.t[-1])
    amplitude, period = oscillation(log.t[fall], log["pitch_deg"][fall])
    read_end = V3_RELEASE_S + V3_READ_S[1]
    notes = [f"eq 4.5 terminal rate for this preset: {theory:.3f} m/s (thesis theory 1.79 m/s)",
             f"reaches the ground {ground_s - V3_RELEASE_S:.1f} s after release",
             f"pitch oscillation in the fall: {amplitude:.1f} deg peak to peak, period "
             f"{period:.1f} s, starting at release (the thrusters no longer trim the CG's x "
             "offset)"]
    return Outcome(f"w_ss = {rate:.3f} m/s (read 5-8 s after release)",
                   [Check("descent rate 5-8 s after release", rate, *V3_BAND, "m/s"),
                    Check("height at the end of the reading window", float(
                        np.interp(read_end, log.t, log["height_m"])), lo=0.2, unit="m")],
                   {"drop": log}, notes)


def open_loop_drop_scenario(preset: str, seconds: float) -> dict[str, Any]:
    """Released from rest 300 m up with the thrusters off (no hover first)."""
    return {"name": "V3 open loop: release at 300 m", "duration_s": seconds, "preset": preset,
            "initial": {"height_m": 300.0},
            "phases": [{"at_s": 0, "mode": "manual", "thrust_n": [0] * 4, "servo_deg": [0] * 4}]}


def descent_rate_log(preset: str, seconds: float = 40.0) -> np.ndarray:
    """Released from rest 300 m up with the thrusters off: downward velocity at 50 Hz."""
    return fly(open_loop_drop_scenario(preset, seconds))["vd_mps"]


def v3_open() -> Outcome:
    log = fly(open_loop_drop_scenario("flight-2012-04-12", 10.0))
    rate = early_fall_rate(log, 0.0)
    theory = terminal_descent_rate(log.params)
    return Outcome(f"w_ss = {rate:.3f} m/s (eq 4.5: {theory:.3f} m/s)",
                   [Check("descent rate 5-8 s after release", rate, *V3_BAND, "m/s"),
                    Check("minus the eq 4.5 rate", rate - theory, -0.05, 0.05, "m/s")],
                   {"open-loop drop": log})


# ----- V4 reaction torque --------------------------------------------------------------------------
V4_BAND = (12.0, 14.0)
V4_FREEZE_S = 40.0
V4_SCENARIO = hover_scenario(
    "V4 hover at 5 m, then frozen z-thrust, servos 0 (sec 4.2.7)", 130.0, 5.0,
    later=[{"at_s": V4_FREEZE_S, "mode": "frozen", "average_s": 20.0, "servo_deg": [0] * 4}])


def reaction_balance_rate_dps(params: Params, thrust_n: np.ndarray) -> float:
    """Yaw rate where damping k_omega r^2 equals the reaction torque k_Q sum(T) (eq 2.16, 2.33)."""
    return math.degrees(math.sqrt(params.k_Q * float(np.sum(thrust_n)) / params.k_omega))


def v4() -> Outcome:
    log = fly(V4_SCENARIO)
    end = log.t[-1]
    steady = log.mean("r_dps", end - 20.0, end)
    thrust, _ = thruster_columns(log, commanded=True)
    expected = reaction_balance_rate_dps(log.params, thrust[-1])
    height = log["height_m"][log.t >= V4_FREEZE_S]
    notes = [f"balance of k_Q sum(T) and k_omega r^2: {expected:.2f} deg/s",
             f"height after the freeze: {height.min():.2f} .. {height.max():.2f} m (thesis: "
             "within +-0.5 m)"]
    return Outcome(f"r = {steady:.2f} deg/s (mean of the last 20 s)",
                   [Check("steady yaw rate, last 20 s", steady, *V4_BAND, "deg/s"),
                    Check("lowest yaw rate, last 20 s",
                          float(log["r_dps"][log.between(end - 20.0, end)].min()), lo=0.0, unit="deg/s")],
                   {"frozen": log}, notes)


def v4_open_loop_scenario(params: Params, seconds: float = 90.0) -> dict[str, Any]:
    """Hover thrusts trimmed by hand (sim.trim), servos at 0, 50 m up."""
    cmd = hover_trim(params)
    return {"name": "V4 open loop: hand-trimmed hover thrusts", "duration_s": seconds,
            "initial": {"height_m": 50.0, **thrust_fields(cmd)},
            "phases": [{"at_s": 0, "mode": "manual", "thrust_n": [float(x) for x in cmd[:4]],
                        "servo_deg": [0] * 4}]}


def open_loop_yaw_rate(seconds: float = 90.0) -> tuple[float, float, FlightLog]:
    """(steady yaw rate over the last 10 s, the reaction-torque balance rate [deg/s], the log),
    open loop."""
    params = load_params()
    log = fly(v4_open_loop_scenario(params, seconds))
    return (log.mean("r_dps", seconds - 10.0, seconds),
            reaction_balance_rate_dps(params, hover_trim(params)[:4]), log)


def v4_open() -> Outcome:
    steady, expected, log = open_loop_yaw_rate()
    return Outcome(f"r = {steady:.2f} deg/s (balance {expected:.2f} deg/s)",
                   [Check("steady yaw rate, last 10 s", steady, *V4_BAND, "deg/s"),
                    Check("relative to the balance rate", steady / expected - 1.0, -0.02, 0.02)],
                   {"open-loop trim": log})


# ----- V5 rotational damping -------------------------------------------------------------------------
V5_RATES_DPS = (40.0, 60.0, 80.0, 120.0)
V5_START_S, V5_STEP_S, V5_AVERAGE_S = 20.0, 30.0, 15.0
V5_SCENARIO = hover_scenario(
    "V5 yaw-rate loop at 40, 60, 80, 120 deg/s (sec 4.2.5)",
    V5_START_S + V5_STEP_S * len(V5_RATES_DPS), 4.0,
    later=[closed_loop(V5_START_S + V5_STEP_S * j, yaw_rate_dps=r) for j, r in enumerate(V5_RATES_DPS)])


def v5() -> Outcome:
    log = fly(V5_SCENARIO)
    p = log.params
    thrust, servo = thruster_columns(log, commanded=False)
    forward, _ = thrust_components(thrust, servo)
    differential = differential_yaw_moment(forward, p.positions)
    reaction = reaction_yaw_torque(thrust, servo, p.k_Q)
    r, m_total, m_diff, m_react = [], [], [], []
    for j in range(len(V5_RATES_DPS)):
        end = V5_START_S + V5_STEP_S * (j + 1)
        w = log.between(end - V5_AVERAGE_S, end - 1e-6)
        r.append(math.radians(log["r_dps"][w].mean()))
        m_total.append(log["mz_thrust_nm"][w].mean())
        m_diff.append(differential[w].mean())
        m_react.append(reaction[w].mean())
    slope = damping_slope(np.array(r), np.array(m_total))
    slope_diff = damping_slope(np.array(r), np.array(m_diff))
    slope_sum = damping_slope(np.array(r), np.array(m_diff) + np.array(m_react))
    table = "; ".join(f"{math.degrees(x):.2f} deg/s: {m:.3f} N m" for x, m in zip(r, m_total))
    band = (0.9 * p.k_omega, 1.1 * p.k_omega)
    notes = [f"M_z,thruster (mz_thrust_nm, averaged over the last {V5_AVERAGE_S:g} s of each "
             f"step) at the measured r: {table} (thesis Table 4-6: 1.95, 2.86, 4.30, 8.08 N m)",
             "mz_thrust_nm is the thrusters' total yaw moment including the reaction torque, which"
             " is what balances k_omega r^2 in a steady turn (eq 2.41)",
             f"the differential-thrust moment alone (eq 2.40) gives a slope of {slope_diff:.3f} "
             "N m/(rad/s)^2: it leaves out the reaction torque that helps the turn",
             "thesis flight test: k_omega about 2.0 (theory 4.42) N m/(rad/s)^2"]
    return Outcome(f"k_omega = {slope:.3f} N m/(rad/s)^2 (configured {p.k_omega:g})",
                   [Check("slope of M_z,thruster against r^2 (eq 2.41)", slope, *band, "N m/(rad/s)^2"),
                    Check("slope of eq 2.40 + k_Q sum(T cos alpha) (from the thrusts)", slope_sum,
                          *band, "N m/(rad/s)^2")],
                   {"yaw-rate steps": log}, notes)


# ----- V6 Munk moment -----------------------------------------------------------------------------
V6_FREEZE_S, V6_WATCH_S, V6_DEPARTURE_DEG = 60.0, 30.0, 30.0
V6_SPEED_MPS = 1.0
# Sec 4.2.8's second simulation: the IMU offsets it found by trial and error (roll +1, pitch +4 deg).
V6_TEST2_SETPOINTS = {"roll_deg": 1.0, "pitch_deg": 4.0}


def v6_scenario(**setpoints: float) -> dict[str, Any]:
    """Hover, then 1 m/s forward (with `setpoints`), then the thrusts frozen at their 10 s average."""
    return hover_scenario(
        "V6 1 m/s forward, then frozen thrusts (sec 4.2.8)", V6_FREEZE_S + V6_WATCH_S, 4.0,
        later=[closed_loop(20.0, u_mps=V6_SPEED_MPS, **setpoints),
               {"at_s": V6_FREEZE_S, "mode": "frozen", "average_s": 10.0}])


V6_SCENARIO = v6_scenario()


def departure_deg(log: FlightLog, column: str, t0: float, t1: float) -> float:
    """Largest |angle - angle at t0| over [t0, t1] (the angle unwrapped) [deg]."""
    w = log.between(t0, t1)
    angle = np.degrees(np.unwrap(np.radians(log[column][w])))
    return float(np.max(np.abs(angle - angle[0])))


def pitch_stability_boundary(params: Params, u_mps: float) -> float:
    """z_cg* = (m22 - m11) u^2 / (m g) [m]: the CG depth at which the pendulum's pitch stiffness
    m g z_cg equals the Munk moment's (m22 - m11) u^2 (eq 4.12 with w = u theta); a shallower CG
    is statically unstable in pitch at forward speed u (validation-cases.md V6)."""
    return (params.m22 - params.m11) * u_mps ** 2 / (params.mass * params.g)


V6_CG_DEPTHS_M = (0.05, 0.02)  # CG depths shallower than the boundary z_cg* (r_cg z is assumed)


def with_cg_depth(scenario: dict[str, Any], z_m: float) -> dict[str, Any]:
    """`scenario` with the CG `z_m` below the CB (its x and y as configured)."""
    x, y, _ = load_params(scenario.get("preset", "mk2")).r_cg
    return {**scenario, "params": {**scenario.get("params", {}), "r_cg": [x, y, z_m]}}


def v6_pitch_evidence(boundary: float) -> list[str]:
    """What the thesis' second set of initial conditions and other CG depths (beside the
    static-stability boundary z_cg* `boundary`) do to V6's pitch, and the CG depths to the LLC
    pitch step."""
    test2 = fly(v6_scenario(**V6_TEST2_SETPOINTS))
    end = V6_FREEZE_S + V6_WATCH_S
    out = [f"with sec 4.2.8's second initial conditions (roll_d +1, pitch_d +4 deg before the "
           f"freeze): yaw departs {departure_deg(test2, 'yaw_deg', V6_FREEZE_S, end):.1f} deg, pitch "
           f"{departure_deg(test2, 'pitch_deg', V6_FREEZE_S, end):.1f} deg"]
    for z in V6_CG_DEPTHS_M:
        pitch = departure_deg(fly(with_cg_depth(V6_SCENARIO, z)), "pitch_deg", V6_FREEZE_S,
                              V6_FREEZE_S + V6_WATCH_S)
        step = step_response(*_pitch_step(fly(with_cg_depth(LLC_SCENARIO, z))))
        inside = step.settling_s <= LLC_SETTLING_MAX_S and step.overshoot <= LLC_OVERSHOOT_MAX
        out.append(f"z_cg = {z:g} m ({'deeper' if z > boundary else 'shallower'} than z_cg*): pitch "
                   f"departs {pitch:.1f} deg; the LLC pitch step overshoots "
                   f"{100 * step.overshoot:.0f} % and settles in {step.settling_s:.1f} s "
                   f"({'inside' if inside else 'outside'} the LLC case's bands)")
    out.append("the CG depth r_cg z is assumed (mk2-parameters.md): it is for flight data to identify")
    return out


def v6() -> Outcome:
    log = fly(V6_SCENARIO)
    p = log.params
    u, v, w = log["u_mps"], log["v_mps"], log["w_mps"]
    eq_4_12 = munk_moment_eq_4_12(p.m11, p.m22, u, v, w)
    model = np.array([munk_moment(p.rho * p.volume, p.m11, p.m22, *x) for x in zip(u, v, w)])
    mismatch = float(np.max(np.abs(eq_4_12 - model)))
    end = V6_FREEZE_S + V6_WATCH_S
    yaw = departure_deg(log, "yaw_deg", V6_FREEZE_S, end)
    pitch = departure_deg(log, "pitch_deg", V6_FREEZE_S, end)
    after = log.between(V6_FREEZE_S, end)
    z_cg, boundary = p.r_cg[2], pitch_stability_boundary(p, V6_SPEED_MPS)
    u_freeze = float(np.interp(V6_FREEZE_S, log.t, u))
    stiffer = ("the pendulum is stiffer than the Munk moment: statically stable in pitch"
               if z_cg > boundary else
               "the Munk moment is stiffer than the pendulum: statically unstable in pitch")
    notes = [f"pitch is reported, not banded (validation-cases.md V6): it departs {pitch:.1f} deg "
             f"within 30 s; the CG depth z_cg = {z_cg:.2f} m (assumed, mk2-parameters.md) is "
             f"{'deeper' if z_cg > boundary else 'shallower'} than the static-stability boundary "
             f"z_cg* = (m22 - m11) u^2 / (m g) = {boundary:.3f} m at {V6_SPEED_MPS:g} m/s "
             f"({pitch_stability_boundary(p, u_freeze):.3f} m at the {u_freeze:.3f} m/s of the "
             f"freeze), so {stiffer}",
             f"pitch restoring stiffness m g z_cg = {p.mass * p.g * z_cg:.2f} N m/rad against "
             f"the Munk pitch stiffness (m22 - m11) u^2 = {(p.m22 - p.m11) * V6_SPEED_MPS ** 2:.2f} "
             f"N m/rad at {V6_SPEED_MPS:g} m/s",
             f"after the freeze the Munk moment reaches |M_y| {np.abs(eq_4_12[after, 1]).max():.3f}"
             f" N m and |M_z| {np.abs(eq_4_12[after, 2]).max():.3f} N m; the logged Munk moment is "
             "the model's term of eq 2.10, -(v - v_w) x M_Da (v - v_w), on the logged u, v, w (no "
             "wind), against eq 4.12 on the same samples",
             *v6_pitch_evidence(boundary)]
    return Outcome(f"yaw departs {yaw:.1f} deg in 30 s; logged Munk moment = eq 4.12 to "
                   f"{mismatch:.1e} N m; pitch (reported) {pitch:.1f} deg, z_cg {z_cg:.2f} m beside "
                   f"z_cg* {boundary:.3f} m",
                   [Check("yaw departure within 30 s of freezing", yaw, lo=V6_DEPARTURE_DEG, unit="deg"),
                    Check("logged Munk moment minus eq 4.12", mismatch, hi=1e-9, unit="N m")],
                   {"frozen at 1 m/s": log}, notes)


# ----- V7, V8 guidance ------------------------------------------------------------------------------
MISSION_S = 180.0


def mission_scenario(law: str, wind_mps: float) -> dict[str, Any]:
    """Sec 3.3.1.1 / 3.3.2.5: 10 s climb to 4 m from rest on the ground, then Table 3-2."""
    return {"name": f"Table 3-2 mission, {law} guidance, wind {wind_mps:g} m/s from the north",
            "duration_s": MISSION_S, "wind": {"speed_mps": wind_mps, "from_deg": 0.0},
            "phases": [closed_loop(0, **hover_setpoints(4.0)),
                       {"at_s": 10.0, "mode": "waypoint", "guidance": law, "waypoints": TABLE_3_2}]}


V7_OVERSHOOT_MAX_M = 4.0  # validation-cases.md V7: the law as printed, 4 m switch radius
V7_THESIS_DYNAMIC_M, V7_THESIS_GHOST_M = 3.0, 6.0  # sec 3.3.2.5: "under 3 m"; sec 3.3.1.1: about 6 m
V7_SWITCH_RADII_M = (5.0, 6.0)  # a sensitivity beside the 4 m of sec 3.3.1.1


def switch_radius_sweep() -> str:
    """The dynamic law's overshoot at each turn with other wayline switch radii."""
    runs = []
    for radius in V7_SWITCH_RADII_M:
        document = mission_scenario("dynamic", 0.0)
        document["phases"][1]["hlc"] = {"switch_radius_m": radius}
        overshoots = turn_overshoots(fly(document), TABLE_3_2)
        runs.append(f"{radius:g} m: " + ", ".join(f"{x:.2f}" for x in overshoots) + " m")
    return ("sec 3.3.1.1 gives the 4 m switch radius for both laws' simulations; with larger radii "
            "(a sensitivity, not another reading) the dynamic law overshoots the turns by "
            + "; ".join(runs))


def fly_both_laws(wind_mps: float) -> dict[str, FlightLog]:
    return {law: fly(mission_scenario(law, wind_mps)) for law in ("dynamic", "ghost")}


def completion_check(law: str, log: FlightLog) -> Check:
    return Check(f"{law} guidance completes the mission (time)", mission_end_time(log),
                 0.0, MISSION_S, "s")


def switch_samples(log: FlightLog) -> np.ndarray:
    """Indices of the samples at which the target moves on to the next waypoint (each the first
    sample of the new wayline)."""
    target = np.nan_to_num(log["wp_index"], nan=-1.0)
    return np.nonzero((np.diff(target) > 0) & (target[:-1] >= 1))[0] + 1


def crab_at_switches(log: FlightLog) -> list[float]:
    """Heading minus course [deg] (positive: the nose right of the ground track) at each switch
    to the next wayline: the sideslip the airship carries into each turn."""
    course = np.degrees(np.arctan2(log["ve_mps"], log["vn_mps"]))
    return [float(angle_difference_deg(log["yaw_deg"][i], course[i])) for i in switch_samples(log)]


def carried_into_turns(log: FlightLog) -> str:
    """What the airship carries from each wayline's end into the next turn (its crab, cross-track
    error and sideslip), and how fast the cross-flow drag of such a sideslip (eq B-2 with the
    airspeed all cross-flow) turns a 1 m/s ground track: F / ((m + m22) V)."""
    ends = switch_samples(log) - 1
    v = log["v_mps"][ends]
    p = log.params
    drag = build_model(p).scalars[P_KN] * float(np.mean(np.abs(v))) ** 2
    track_rate = math.degrees(drag / (p.mass + p.m22))  # deg/s at V = 1 m/s

    def listed(values, fmt: str) -> str:
        return ", ".join(format(x, fmt) for x in values)

    return ("at the switches into those turns (dynamic; the turns are to the left): heading minus "
            f"course {listed(crab_at_switches(log), '+.1f')} deg, y_t on the wayline left "
            f"{listed(log['xtrack_m'][ends], '+.2f')} m, sideslip v {listed(v, '+.2f')} m/s; "
            f"the cross-flow drag at their mean |v|, {drag:.3f} N, turns a 1 m/s ground track by "
            f"only {track_rate:.2f} deg/s: so while psi_d turns toward the line, the heading swings "
            "past the course, and on the 40 m straights it does not settle on the track tangent as "
            "sec 3.3.2.5 reports")


def v7() -> Outcome:
    logs = fly_both_laws(0.0)
    dynamic = turn_overshoots(logs["dynamic"], TABLE_3_2)
    ghost = turn_overshoots(logs["ghost"], TABLE_3_2)
    per_turn = ", ".join(f"{d:.2f}/{g:.2f}" for d, g in zip(dynamic, ghost))
    flying = logs["dynamic"].modes == "waypoint"
    notes = [f"dynamic guidance, the law as printed (eq 3.8-3.27) with Table 4-9's gains and the "
             f"4 m switch radius: largest distance from the path at the turns {max(dynamic):.2f} m "
             f"beside the thesis' under {V7_THESIS_DYNAMIC_M:g} m (band: under "
             f"{V7_OVERSHOOT_MAX_M:g} m; independent literal implementations of the law on this "
             "model land at 3.4-3.9 m, validation-cases.md V7)",
             f"overshoot at the turns (waypoints 2, 3, 4), dynamic/ghost: {per_turn} m",
             "both laws turn at the 15 deg/s psi_d rate limit; the finless hull side-slips through "
             f"the turns (|v| up to {np.abs(logs['dynamic']['v_mps'][flying]).max():.2f} m/s with "
             "the dynamic law)",
             carried_into_turns(logs["dynamic"]),
             f"ghost guidance (sec 3.3.1.1): largest overshoot {max(ghost):.2f} m beside the "
             f"thesis' about {V7_THESIS_GHOST_M:g} m (reported, not banded; the ghost law is not "
             "tuned to reach it)", switch_radius_sweep()]
    return Outcome(f"dynamic {max(dynamic):.2f} m (thesis < {V7_THESIS_DYNAMIC_M:g} m), ghost "
                   f"{max(ghost):.2f} m (thesis about {V7_THESIS_GHOST_M:g} m) at the turns",
                   [Check("dynamic guidance: largest distance from the path at the turns",
                          max(dynamic), hi=V7_OVERSHOOT_MAX_M, unit="m"),
                    completion_check("dynamic", logs["dynamic"]),
                    completion_check("ghost", logs["ghost"])],
                   logs, notes, TABLE_3_2)


V8_WIND_MPS = 0.83
V8_HEADING_DEG = {1: 55.0, 3: -55.0}
V8_HEADING_TOLERANCE_DEG = 10.0


def settled_mean(log: FlightLog, column: str, targets: Sequence[int], absolute: bool = False) -> float:
    """Mean of a column over the settled part (last third) of the waylines to `targets`."""
    mask = np.any([settled_on_wayline(log, k) for k in targets], axis=0)
    values = log[column][mask]
    return float(np.mean(np.abs(values) if absolute else values))


def v8() -> Outcome:
    logs = fly_both_laws(V8_WIND_MPS)
    dyn, ghost = logs["dynamic"], logs["ghost"]
    headings = {k: settled_mean(dyn, "yaw_deg", [k]) for k in V8_HEADING_DEG}
    xt_dyn = settled_mean(dyn, "xtrack_m", [1, 3], absolute=True)
    xt_ghost = settled_mean(ghost, "xtrack_m", [1, 3], absolute=True)
    checks = [Check(f"dynamic guidance: settled heading on wayline {k}", headings[k],
                    target - V8_HEADING_TOLERANCE_DEG, target + V8_HEADING_TOLERANCE_DEG, "deg")
              for k, target in V8_HEADING_DEG.items()]
    checks += [Check("dynamic guidance: mean |y_t| settled on waylines 1 and 3", xt_dyn, hi=0.5, unit="m"),
               Check("ghost over dynamic mean |y_t| on waylines 1 and 3", xt_ghost / max(xt_dyn, 1e-9),
                     lo=3.0),
               completion_check("dynamic", dyn)]
    notes = [f"ghost guidance: settled heading {settled_mean(ghost, 'yaw_deg', [1]):.1f} / "
             f"{settled_mean(ghost, 'yaw_deg', [3]):.1f} deg on waylines 1 / 3, mean |y_t| "
             f"{xt_ghost:.2f} m; mission end at {mission_end_time(ghost):.1f} s",
             "settled = the last third of the time on the wayline"]
    return Outcome(f"heading {headings[1]:.1f} / {headings[3]:.1f} deg on waylines 1 / 3; mean |y_t| "
                   f"dynamic {xt_dyn:.2f} m, ghost {xt_ghost:.2f} m", checks, logs, notes, TABLE_3_2)


# ----- V9 gyroscopic moment -------------------------------------------------------------------------
def v9_scenario(gyroscopic: float) -> dict[str, Any]:
    """Region A of Fig 2-17: pitch and yaw steps at zero speed (moderate: region C has the
    large yaw change)."""
    return hover_scenario(
        f"V9 pitch and yaw steps at zero speed, gyroscopic {gyroscopic:g}", 70.0, 4.0,
        params={"gyroscopic": gyroscopic},
        later=[closed_loop(10.0, pitch_deg=10.0), closed_loop(25.0, yaw_deg=45.0),
               closed_loop(40.0, pitch_deg=-10.0), closed_loop(55.0, pitch_deg=0.0, yaw_deg=0.0)])


def v9() -> Outcome:
    logs = {"with gyroscopic": fly(v9_scenario(1.0)), "without": fly(v9_scenario(0.0))}
    a, b = logs.values()
    diffs = {c: float(np.max(np.abs(angle_difference_deg(a[c], b[c]))))
             for c in ("roll_deg", "pitch_deg", "yaw_deg")}
    moment = float(np.max(np.abs(np.stack([a[f"m{x}_thrust_nm"] - b[f"m{x}_thrust_nm"]
                                           for x in "xyz"]))))
    return Outcome("largest attitude difference " + ", ".join(
                       f"{c.removesuffix('_deg')} {d:.3f}" for c, d in diffs.items()) + " deg",
                   [Check("largest roll, pitch or yaw difference", max(diffs.values()), hi=0.5, unit="deg")],
                   logs, [f"largest difference of a thruster moment component: {moment:.3f} N m"])


# ----- V10 reaction torque in closed loop ------------------------------------------------------------
V10_SCENARIO = hover_scenario("V10 hover at 4 m (sec 2.4, region D)", 25.0, 4.0)
V10_WINDOW = (10.0, 25.0)
V10_BAND = (-0.3, -0.2)


def v10() -> Outcome:
    log = fly(V10_SCENARIO)
    p = log.params
    thrust, servo = thruster_columns(log, commanded=True)
    forward, _ = thrust_components(thrust, servo)
    w = log.between(*V10_WINDOW)
    differential = float(differential_yaw_moment(forward, p.positions)[w].mean())
    reaction = float(reaction_yaw_torque(thrust, servo, p.k_Q)[w].mean())
    notes = [f"reaction torque k_Q sum(T) = {reaction:.3f} N m; total thruster yaw moment "
             f"(mz_thrust_nm) {log.mean('mz_thrust_nm', *V10_WINDOW):.4f} N m",
             f"the yaw loop has no I term (Table 3-1), so the moment comes from a steady yaw "
             f"error of {-log.mean('yaw_deg', *V10_WINDOW):.2f} deg"]
    return Outcome(f"differential-thrust M_z = {differential:.3f} N m against k_Q sum(T) = "
                   f"{reaction:.3f} N m",
                   [Check("controller's differential-thrust yaw moment", differential, *V10_BAND, "N m"),
                    Check("it plus the reaction torque", differential + reaction, -0.02, 0.02, "N m")],
                   {"hover": log}, notes)


# ----- LLC step (sec 3.2.1) ---------------------------------------------------------------------------
LLC_STEP_DEG, LLC_STEP_S, LLC_HOLD_S = 10.0, 40.0, 30.0
LLC_SETTLING_MAX_S, LLC_OVERSHOOT_MAX = 10.0, 0.25  # sec 3.2.1: "< 10 s", "little overshoot"
LLC_SCENARIO = {
    "name": "LLC pitch step at 0.5 m/s (sec 3.2.1)", "duration_s": LLC_STEP_S + LLC_HOLD_S,
    "phases": [closed_loop(0, roll_deg=0, pitch_deg=0, yaw_deg=0, u_mps=0.5, height_m=5.0),
               closed_loop(LLC_STEP_S, pitch_deg=LLC_STEP_DEG)],
}


def _pitch_step(log: FlightLog) -> tuple[np.ndarray, np.ndarray, float, float, float, float]:
    """The arguments of `step_response` for the LLC scenario's pitch step."""
    return log.t, log["pitch_deg"], LLC_STEP_S, 0.0, LLC_STEP_DEG, LLC_HOLD_S


def llc_step() -> Outcome:
    log = fly(LLC_SCENARIO)
    step = step_response(*_pitch_step(log))
    return Outcome(f"{LLC_STEP_DEG:g} deg pitch step: settles (5 %) in {step.settling_s:.1f} s, "
                   f"overshoot {100 * step.overshoot:.0f} %, final error {step.final_error:.3f} deg",
                   [Check("settling time into 5 % of the step", step.settling_s, hi=LLC_SETTLING_MAX_S,
                          unit="s"),
                    Check("overshoot, fraction of the step", step.overshoot, hi=LLC_OVERSHOOT_MAX),
                    Check("steady-state error", step.final_error, -0.1, 0.1, "deg")],
                   {"pitch step": log},
                   ["'little overshoot' is read as at most 25 % of the step (thesis: 'minimal "
                    "overshoot'); the Table 3-1 pitch gains put the integral zero near the loop's "
                    "natural frequency"])


# ----- the registry -----------------------------------------------------------------------------------
CASES: dict[str, Case] = {case.id: case for case in (
    Case("V1", "ideal fluid", "2.1.2, eq 2.3", "kinetic energy conserved to 1e-6 over 60 s", v1, ()),
    Case("V2", "heaviness and CG, hover", "4.2.2",
         "T_z = 6.91 N (band 6.9 +- 0.4 N); x_cg = 0.0262 m (band: configured +- 0.005 m)",
         v2, ("height", "pitch", "roll", "thrust")),
    Case("V3", "drop test", "4.2.3, Table 4-4",
         "w_ss 1.75-1.86 m/s (band +- 0.1 m/s), theory 1.79 m/s", v3, ("height", "vd", "pitch", "thrust")),
    Case("V3-open", "drop test, open loop from rest", "4.2.3",
         "w_ss 1.75-1.86 m/s (band +- 0.1 m/s), theory 1.79 m/s", v3_open, ()),
    Case("V4", "reaction torque, frozen thrusts", "4.2.7",
         "r settles at 12-14 deg/s (k_omega = 4.42)", v4, ("r", "yaw", "height", "thrust")),
    Case("V4-open", "reaction torque, hand trim", "4.2.7", "r settles at 12-14 deg/s", v4_open, ()),
    Case("V5", "rotational damping", "4.2.5",
         "slope of M_z against r^2 = configured k_omega +- 10 %", v5, ("r", "mz", "height", "thrust")),
    Case("V6", "Munk moment", "4.2.8",
         "unstable in yaw and pitch within 30 s of freezing (band: yaw departs >= 30 deg; pitch "
         "reported beside z_cg* = (m22 - m11) u^2 / (m g)); M_munk = (m22 - m11)[0, uw, -uv]",
         v6, ("u", "yaw", "pitch", "thrust")),
    Case("V7", "guidance, no wind", "3.3.2.5 case 1, 3.3.1.1",
         "dynamic: cross-track at the turns < 3 m (band < 4 m); ghost: about 6 m (reported); "
         "both complete",
         v7, ("ne", "height", "yaw", "pitch", "thrust")),
    Case("V8", "guidance, 0.83 m/s wind from the north", "3.3.2.5 case 2",
         "dynamic: heading about 55 / -55 deg on waylines 1 / 3, cross-track almost nullified; "
         "ghost pushed off course", v8, ("ne", "height", "yaw", "pitch", "thrust")),
    Case("V9", "gyroscopic moment", "2.4 region A",
         "attitude with and without gyroscopic moments differs < 0.5 deg", v9,
         ("pitch", "yaw", "roll", "thrust")),
    Case("V10", "reaction torque, closed loop", "2.4 region D",
         "differential-thrust M_z cancels k_Q sum(T): about -0.2 to -0.3 N m", v10, ("yaw", "mz", "thrust")),
    Case("LLC", "low-level controller pitch step", "3.2.1",
         "settles in < 10 s with little overshoot, no steady-state error", llc_step,
         ("pitch", "u", "height", "thrust")),
)}


def run_case(case_id: str) -> Outcome:
    """Fly one case of CASES and read its figures."""
    return CASES[case_id].fly()
