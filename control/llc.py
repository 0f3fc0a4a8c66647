"""The low-level controller (sec 3.2): five PID loops (roll, pitch, yaw, forward speed, height)
plus the yaw-rate loop of sec 4.2.5, as numba kernels on flat float64 arrays.

Kernel signatures (array layouts and units in control.layout):
    llc_step(params f8[PARAMS_SIZE], state f8[LLC_STATE_SIZE], meas f8[MEAS_SIZE],
             setp f8[SETP_SIZE], dt float [s], cmd_out f8[CMD_SIZE]) -> None
    llc_engage(params, state, meas, setp, prev_cmd f8[CMD_SIZE]) -> None
    llc_retune(old_params, new_params, state) -> None
    llc_reset(params, state) -> None
Each may be called from Python or from inside another @njit function. For many airships at
once, `llc_step_columns` and `llc_engage_at` take the same arrays with one airship per column
(LLC_STATE_SIZE x n, ...): the steps between a tick's rare events, free of branches and libm
calls, then run on SIMD lanes. The one-airship kernels are those with n = 1.

Each loop's output, per thruster [N]:  kP*e + i - kD*d(measurement)/dt.
- The derivative acts on the measurement (eq 3.1's kD*(psi_d_dot - psi_dot) without the
  setpoint's rate, so a setpoint step gives no kick), low-pass filtered at the
  cut-off of the loop's filter: roll and pitch use the Euler-angle rates from the gyros
  (attitude cut-off), yaw the yaw-angle rate (heading cut-off), height -v_down (height cut-off),
  speed the difference of u (velocity cut-off), the yaw-rate loop the difference of r (heading).
- The i-term is stored as the integrator's output in newtons (the field GUI's "set i-terms").
  It integrates kI*e*dt, limited to +-thrust_max, and stops (conditional integration) when a
  step would push further into a saturation: a thruster at thrust_max along the loop's
  direction, or a down-thrust demand the thruster cannot deliver. A loop with kI = 0 keeps its
  i-term as a constant trim; the height i-term starts at the hover share (P_HOVER_TRIM).
- The yaw error is wrapped to +-pi. A NaN yaw-rate setpoint selects the yaw loop, a number the
  yaw-rate loop; on a switch the new loop's i-term takes over the old one's output if it has
  integral action.
"""

from __future__ import annotations

import math

import numpy as np

from accel.kernels import column, kernel, lane_kernel
from accel.lanemath import sincos
from control.allocation import LOOP_AXIS, LOOP_SIGN, allocate, forward_demand, up_demand
from control.kinematics import body_forward_speed, euler_rates, lowpass_gain, wrap_angle
from control.layout import (
    C_SERVO,
    C_THRUST,
    F_ATTITUDE,
    F_HEADING,
    F_HEIGHT,
    F_VELOCITY,
    L_HEIGHT,
    L_PITCH,
    L_ROLL,
    L_SPEED,
    L_YAW,
    L_YAW_RATE,
    LLC_STATE_SIZE,
    M_DOWN,
    M_P,
    M_PITCH,
    M_Q,
    M_R,
    M_ROLL,
    M_VD,
    M_VE,
    M_VN,
    M_YAW,
    N_FILTERS,
    N_LOOPS,
    N_THRUSTERS,
    P_CUTOFF,
    P_GAIN,
    P_HOVER_TRIM,
    P_THRUST_MAX,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    S_YAW_RATE,
    T_D,
    T_I,
    T_P,
    X_ERR,
    X_FILT,
    X_FRESH,
    X_ITERM,
    X_LP_CUTOFF,
    X_LP_DT,
    X_LP_GAIN,
    X_OUT,
    X_R_PREV,
    X_U_PREV,
    X_YAW_RATE_ON,
)

LOOP_FILTER = np.zeros(N_LOOPS, dtype=np.int64)
LOOP_FILTER[L_ROLL] = LOOP_FILTER[L_PITCH] = F_ATTITUDE
LOOP_FILTER[L_YAW] = LOOP_FILTER[L_YAW_RATE] = F_HEADING
LOOP_FILTER[L_SPEED] = F_VELOCITY
LOOP_FILTER[L_HEIGHT] = F_HEIGHT
_EXCESS_TOL = 1e-9  # N; below this a thruster delivers its demand


@lane_kernel
def _gain(params: np.ndarray, loop: int, term: int) -> float:
    return params[P_GAIN + 3 * loop + term]


@kernel
def llc_reset(params: np.ndarray, state: np.ndarray) -> None:
    """Reset `state` in place: integrators 0 except the height trim, filters restart."""
    state[:] = 0.0
    state[X_FRESH] = 1.0
    state[X_ITERM + L_HEIGHT] = params[P_HOVER_TRIM]


def llc_initial_state(params: np.ndarray) -> np.ndarray:
    """A fresh LLC state: all i-terms 0 except height, which starts at params[P_HOVER_TRIM]
    (default 6.91 N / 4 = 1.73 N per thruster, the hover up-thrust measured in sec 4.2.2;
    override it with `GainSet.to_params(hover_trim_n=...)` or by setting the i-term)."""
    state = np.empty(LLC_STATE_SIZE)
    llc_reset(params, state)
    return state


@lane_kernel
def _measured(meas: np.ndarray, i: int) -> tuple[float, float, float, float, float, float]:
    """(phi_dot, theta_dot, psi_dot, h_dot, u, r) from airship i's measurement."""
    sr, cr = sincos(meas[M_ROLL, i])
    sp, cp = sincos(meas[M_PITCH, i])
    sy, cy = sincos(meas[M_YAW, i])
    phi_dot, theta_dot, psi_dot = euler_rates(sr, cr, sp, cp, meas[M_P, i], meas[M_Q, i], meas[M_R, i])
    u = body_forward_speed(meas[M_VN, i], meas[M_VE, i], meas[M_VD, i], sp, cp, sy, cy)
    return phi_dot, theta_dot, psi_dot, -meas[M_VD, i], u, meas[M_R, i]


@kernel
def _start_filters(states: np.ndarray, meas: np.ndarray, i: int, yaw_rate_on: bool) -> None:
    """Start the derivative filters at the measured rates (differenced signals at 0)."""
    phi_dot, theta_dot, psi_dot, h_dot, u, r = _measured(meas, i)
    states[X_FILT + L_ROLL, i] = phi_dot
    states[X_FILT + L_PITCH, i] = theta_dot
    states[X_FILT + L_YAW, i] = psi_dot
    states[X_FILT + L_HEIGHT, i] = h_dot
    states[X_FILT + L_SPEED, i] = 0.0
    states[X_FILT + L_YAW_RATE, i] = 0.0
    states[X_U_PREV, i] = u
    states[X_R_PREV, i] = r
    states[X_YAW_RATE_ON, i] = 1.0 if yaw_rate_on else 0.0
    states[X_FRESH, i] = 0.0


@kernel
def _update_lowpass_gains(params: np.ndarray, states: np.ndarray, i: int, dt: float) -> None:
    """Recompute the filters' blend factors when dt or a cut-off changed (exp is costly)."""
    same = states[X_LP_DT, i] == dt
    for f in range(N_FILTERS):
        same = same and states[X_LP_CUTOFF + f, i] == params[P_CUTOFF + f]
    if not same:
        states[X_LP_DT, i] = dt
        for f in range(N_FILTERS):
            states[X_LP_CUTOFF + f, i] = params[P_CUTOFF + f]
            states[X_LP_GAIN + f, i] = lowpass_gain(params[P_CUTOFF + f], dt)


@lane_kernel
def _filtered(states: np.ndarray, i: int, loop: int, raw: float) -> None:
    """One step of the loop's first-order derivative filter (gains from _update_lowpass_gains)."""
    states[X_FILT + loop, i] += states[X_LP_GAIN + LOOP_FILTER[loop], i] * (raw - states[X_FILT + loop, i])


@lane_kernel
def _errors(meas: np.ndarray, setps: np.ndarray, i: int,
            u: float) -> tuple[float, float, float, float, float, float]:
    """Errors (roll, pitch, yaw wrapped to +-pi, speed, height, yaw rate or 0 when off)."""
    yaw_rate_error = 0.0 if math.isnan(setps[S_YAW_RATE, i]) else setps[S_YAW_RATE, i] - meas[M_R, i]
    return (setps[S_ROLL, i] - meas[M_ROLL, i], setps[S_PITCH, i] - meas[M_PITCH, i],
            wrap_angle(setps[S_YAW, i] - meas[M_YAW, i]), setps[S_U, i] - u,
            setps[S_HEIGHT, i] + meas[M_DOWN, i], yaw_rate_error)


@lane_kernel
def _pd_part(params: np.ndarray, states: np.ndarray, i: int, loop: int, error: float) -> float:
    """kP*e - kD*d(meas)/dt of a loop, with its current filtered derivative."""
    return _gain(params, loop, T_P) * error - _gain(params, loop, T_D) * states[X_FILT + loop, i]


@lane_kernel
def _output(params: np.ndarray, states: np.ndarray, i: int, loop: int, error: float) -> float:
    """Loop output kP*e + i - kD*d(meas)/dt [N per thruster]; stores error and output."""
    out = _pd_part(params, states, i, loop, error) + states[X_ITERM + loop, i]
    states[X_ERR + loop, i] = error
    states[X_OUT + loop, i] = out
    return out


@lane_kernel
def _limited_iterm(params: np.ndarray, value: float) -> float:
    limit = params[P_THRUST_MAX]
    return min(max(value, -limit), limit)


@lane_kernel
def _winds_up(excess: tuple, loop: int, delta: float) -> bool:
    """True when adding `delta` to the loop's output pushes a saturated thruster further
    (`excess`: each thruster's demanded minus delivered force, forward then up)."""
    axis = LOOP_AXIS[loop]
    winds = False
    for t in range(N_THRUSTERS):
        e = excess[2 * t + axis]
        winds |= (abs(e) > _EXCESS_TOL) & (e * LOOP_SIGN[loop, t] * delta > 0.0)
    return winds


@lane_kernel
def _integrate(params: np.ndarray, states: np.ndarray, i: int, loop: int, error: float,
               excess: tuple, dt: float, active: bool = True) -> None:
    """One conditional-integration step of a loop's i-term (anti-windup), if `active`."""
    delta = _gain(params, loop, T_I) * error * dt
    iterm = states[X_ITERM + loop, i]
    held = (not active) | (delta == 0.0) | _winds_up(excess, loop, delta)
    states[X_ITERM + loop, i] = iterm if held else _limited_iterm(params, iterm + delta)


@lane_kernel
def _preparing(params: np.ndarray, states: np.ndarray, dt: float, i: int) -> bool:
    """Whether `_prepare` has work this tick: the first tick, or dt or a cut-off changed
    (branch-free, so that most ticks find out on SIMD lanes that none has)."""
    due = (states[X_FRESH, i] != 0.0) | (states[X_LP_DT, i] != dt)
    for f in range(N_FILTERS):
        due |= states[X_LP_CUTOFF + f, i] != params[P_CUTOFF + f]
    return due


@lane_kernel
def _handing_over(states: np.ndarray, setps: np.ndarray, i: int) -> bool:
    """Whether `_hand_over` has work this tick: the yaw-rate setpoint appeared or went."""
    return math.isnan(setps[S_YAW_RATE, i]) == (states[X_YAW_RATE_ON, i] != 0.0)


@kernel
def _prepare(params: np.ndarray, states: np.ndarray, meas: np.ndarray, setps: np.ndarray,
             dt: float, i: int) -> None:
    """A tick's rare work, first: start the filters on the first tick, and recompute their
    blend factors when dt or a cut-off changed."""
    if states[X_FRESH, i] != 0.0:
        _start_filters(states, meas, i, not math.isnan(setps[S_YAW_RATE, i]))
    _update_lowpass_gains(params, states, i, dt)


@lane_kernel
def _filter(states: np.ndarray, meas: np.ndarray, dt: float, i: int) -> None:
    """Step the six derivative filters on this measurement (u kept in X_U_PREV)."""
    phi_dot, theta_dot, psi_dot, h_dot, u, r = _measured(meas, i)
    u_dot = (u - states[X_U_PREV, i]) / dt
    r_dot = (r - states[X_R_PREV, i]) / dt
    states[X_U_PREV, i] = u
    states[X_R_PREV, i] = r
    _filtered(states, i, L_ROLL, phi_dot)
    _filtered(states, i, L_PITCH, theta_dot)
    _filtered(states, i, L_YAW, psi_dot)
    _filtered(states, i, L_SPEED, u_dot)
    _filtered(states, i, L_HEIGHT, h_dot)
    _filtered(states, i, L_YAW_RATE, r_dot)


@kernel
def _hand_over(params: np.ndarray, states: np.ndarray, meas: np.ndarray, setps: np.ndarray,
               i: int) -> None:
    """When the yaw-rate setpoint appears or goes (NaN: the yaw loop), the loop taking over the
    x channel starts its i-term at the other's last output, if it has integral action."""
    yaw_rate_on = not math.isnan(setps[S_YAW_RATE, i])
    if yaw_rate_on == (states[X_YAW_RATE_ON, i] != 0.0):
        return
    loop, old_loop = (L_YAW_RATE, L_YAW) if yaw_rate_on else (L_YAW, L_YAW_RATE)
    error = (setps[S_YAW_RATE, i] - meas[M_R, i] if yaw_rate_on
             else wrap_angle(setps[S_YAW, i] - meas[M_YAW, i]))
    if _gain(params, loop, T_I) > 0.0:
        states[X_ITERM + loop, i] = _limited_iterm(
            params, states[X_OUT + old_loop, i] - _pd_part(params, states, i, loop, error))
    states[X_YAW_RATE_ON, i] = 1.0 if yaw_rate_on else 0.0


@lane_kernel
def _thruster(params: np.ndarray, cmds: np.ndarray, i: int, t: int,
              o_speed: float, o_x: float, o_height: float, o_roll: float,
              o_pitch: float) -> tuple[float, float]:
    """Thruster t's demands from the loops' outputs, allocated to its thrust and servo angle;
    returns what it cannot deliver, forward and up, for the anti-windup."""
    fwd = forward_demand(t, o_speed, o_x)
    up = up_demand(t, o_height, o_roll, o_pitch)
    thrust, alpha, fwd_done, up_done = allocate(fwd, up, params[P_THRUST_MAX])
    cmds[C_THRUST + t, i] = thrust
    cmds[C_SERVO + t, i] = alpha
    return fwd - fwd_done, up - up_done


@lane_kernel
def _command(params: np.ndarray, states: np.ndarray, meas: np.ndarray, setps: np.ndarray,
             dt: float, cmds: np.ndarray, i: int) -> None:
    """The loops' outputs, their allocation to thrust and servo angle, and the integrators' step."""
    yaw_rate_on = not math.isnan(setps[S_YAW_RATE, i])
    e_roll, e_pitch, e_yaw, e_speed, e_height, e_rate = _errors(meas, setps, i, states[X_U_PREV, i])
    o_roll = _output(params, states, i, L_ROLL, e_roll)
    o_pitch = _output(params, states, i, L_PITCH, e_pitch)
    o_yaw = _output(params, states, i, L_YAW, e_yaw)
    o_rate = _output(params, states, i, L_YAW_RATE, e_rate)
    o_speed = _output(params, states, i, L_SPEED, e_speed)
    o_height = _output(params, states, i, L_HEIGHT, e_height)
    o_x_differential = o_rate if yaw_rate_on else o_yaw

    # The four thrusters spelled out (a loop would stay rolled, and the airships' loop scalar);
    # the excess forces and the errors go on in registers (stored and re-read, they would keep
    # the loop off SIMD lanes).
    x0, u0 = _thruster(params, cmds, i, 0, o_speed, o_x_differential, o_height, o_roll, o_pitch)
    x1, u1 = _thruster(params, cmds, i, 1, o_speed, o_x_differential, o_height, o_roll, o_pitch)
    x2, u2 = _thruster(params, cmds, i, 2, o_speed, o_x_differential, o_height, o_roll, o_pitch)
    x3, u3 = _thruster(params, cmds, i, 3, o_speed, o_x_differential, o_height, o_roll, o_pitch)
    excess = (x0, u0, x1, u1, x2, u2, x3, u3)

    _integrate(params, states, i, L_ROLL, e_roll, excess, dt)
    _integrate(params, states, i, L_PITCH, e_pitch, excess, dt)
    _integrate(params, states, i, L_YAW, e_yaw, excess, dt, not yaw_rate_on)  # the x channel's
    _integrate(params, states, i, L_YAW_RATE, e_rate, excess, dt, yaw_rate_on)
    _integrate(params, states, i, L_SPEED, e_speed, excess, dt)
    _integrate(params, states, i, L_HEIGHT, e_height, excess, dt)


@kernel
def llc_step_columns(params: np.ndarray, states: np.ndarray, meas: np.ndarray, setps: np.ndarray,
                     dt: float, cmds: np.ndarray) -> None:
    """One LLC tick of every airship, one per column of `states`, `meas`, `setps` and `cmds`
    (the commands out): each step for all airships in turn, the filters' and the commands'
    on SIMD lanes; the rare steps airship by airship, on the ticks that have them."""
    n = states.shape[1]
    preparing = handing_over = 0
    for i in range(n):
        preparing += _preparing(params, states, dt, i)
        handing_over += _handing_over(states, setps, i)
    if preparing:
        for i in range(n):
            _prepare(params, states, meas, setps, dt, i)
    for i in range(n):
        _filter(states, meas, dt, i)
    if handing_over:
        for i in range(n):
            _hand_over(params, states, meas, setps, i)
    for i in range(n):
        _command(params, states, meas, setps, dt, cmds, i)


@kernel
def llc_step(params: np.ndarray, state: np.ndarray, meas: np.ndarray, setp: np.ndarray,
             dt: float, cmd_out: np.ndarray) -> None:
    """One LLC tick: measurement and setpoints in, thrust and servo commands out (cmd_out)."""
    llc_step_columns(params, column(state), column(meas), column(setp), dt, column(cmd_out))


@kernel
def _command_share(cmds: np.ndarray, i: int, loop: int) -> float:
    """The part of a command that lies along a loop's thruster pattern [N per thruster]
    (least squares: the patterns of eq 3.1, 3.2 and analogues are orthogonal)."""
    share = 0.0
    for t in range(N_THRUSTERS):
        thrust, alpha = cmds[C_THRUST + t, i], cmds[C_SERVO + t, i]
        component = thrust * math.cos(alpha) if LOOP_AXIS[loop] == 1 else thrust * math.sin(alpha)
        share += LOOP_SIGN[loop, t] * component
    return share / N_THRUSTERS


@kernel
def llc_engage_at(params: np.ndarray, states: np.ndarray, meas: np.ndarray, setps: np.ndarray,
                  prev_cmds: np.ndarray, i: int) -> None:
    """`llc_engage` of airship i of many (one per column)."""
    yaw_rate_on = not math.isnan(setps[S_YAW_RATE, i])
    _start_filters(states, meas, i, yaw_rate_on)
    total = 0.0
    for t in range(N_THRUSTERS):
        total += prev_cmds[C_THRUST + t, i]
    if total <= 0.0:
        return
    yaw_loop = L_YAW_RATE if yaw_rate_on else L_YAW
    for loop in (L_ROLL, L_PITCH, yaw_loop, L_SPEED, L_HEIGHT):
        if _gain(params, loop, T_I) > 0.0:
            share = _command_share(prev_cmds, i, loop)
            states[X_ITERM + loop, i] = _limited_iterm(
                params, share + _gain(params, loop, T_D) * states[X_FILT + loop, i])


@kernel
def llc_engage(params: np.ndarray, state: np.ndarray, meas: np.ndarray, setp: np.ndarray,
               prev_cmd: np.ndarray) -> None:
    """Bumpless hand-over to closed loop, before the first llc_step with the same measurement.

    Restarts the derivative filters at the measured rates. If the previous command had thrust
    (manual or frozen), each loop WITH integral action takes over its share of it, minus its
    D term, so with setpoints equal to the measured state the first command continues the
    previous one (a given setpoint then acts through its P term on top). Loops without
    integral action keep their i-term (a trim), and the anti-symmetric pattern (+,-,+,-) of the
    up-thrusts, which no loop produces, is dropped. After zero thrust (idle), the i-terms are
    kept as they are (the height trim, or what "set i-terms" put there).
    """
    llc_engage_at(params, column(state), column(meas), column(setp), column(prev_cmd), 0)


@kernel
def llc_retune(old_params: np.ndarray, new_params: np.ndarray, state: np.ndarray) -> None:
    """Bumpless gain change: shift each loop's i-term so that, at the last tick's error and
    filtered derivative, the new gains give the same output as the old ones."""
    if state[X_FRESH] != 0.0:
        return
    states = column(state)
    for loop in range(N_LOOPS):
        error = state[X_ERR + loop]
        shift = (_pd_part(old_params, states, 0, loop, error)
                 - _pd_part(new_params, states, 0, loop, error))
        state[X_ITERM + loop] = _limited_iterm(new_params, state[X_ITERM + loop] + shift)
