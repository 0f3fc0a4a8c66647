"""The low-level controller (sec 3.2): five PID loops (roll, pitch, yaw, forward speed, height)
plus the yaw-rate loop of sec 4.2.5, as numba kernels on flat float64 arrays.

Kernel signatures (array layouts and units in control.layout):
    llc_step(params f8[PARAMS_SIZE], state f8[LLC_STATE_SIZE], meas f8[MEAS_SIZE],
             setp f8[SETP_SIZE], dt float [s], cmd_out f8[CMD_SIZE]) -> None
    llc_engage(params, state, meas, setp, prev_cmd f8[CMD_SIZE]) -> None
    llc_retune(old_params, new_params, state) -> None
    llc_reset(params, state) -> None
Each may be called from Python or from inside another @njit function.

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

from control.allocation import LOOP_AXIS, LOOP_SIGN, allocate, forward_demand, up_demand
from control.jit import kernel
from control.kinematics import body_forward_speed, euler_rates, lowpass_gain, wrap_angle
from control.layout import (
    C_SERVO, C_THRUST, F_ATTITUDE, F_HEADING, F_HEIGHT, F_VELOCITY, L_HEIGHT, L_PITCH, L_ROLL,
    L_SPEED, L_YAW, L_YAW_RATE, LLC_STATE_SIZE, M_DOWN, M_P, M_PITCH, M_Q, M_R, M_ROLL, M_VD,
    M_VE, M_VN, M_YAW, N_FILTERS, N_LOOPS, N_THRUSTERS, P_CUTOFF, P_GAIN, P_HOVER_TRIM, P_THRUST_MAX,
    S_HEIGHT, S_PITCH, S_ROLL, S_U, S_YAW, S_YAW_RATE, T_D, T_I, T_P, X_ERR, X_EXCESS, X_FILT,
    X_FRESH, X_ITERM, X_LP_CUTOFF, X_LP_DT, X_LP_GAIN, X_OUT, X_R_PREV, X_U_PREV, X_YAW_RATE_ON,
)

LOOP_FILTER = np.zeros(N_LOOPS, dtype=np.int64)
LOOP_FILTER[L_ROLL] = LOOP_FILTER[L_PITCH] = F_ATTITUDE
LOOP_FILTER[L_YAW] = LOOP_FILTER[L_YAW_RATE] = F_HEADING
LOOP_FILTER[L_SPEED] = F_VELOCITY
LOOP_FILTER[L_HEIGHT] = F_HEIGHT
_EXCESS_TOL = 1e-9  # N; below this a thruster delivers its demand


@kernel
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


@kernel
def _measured(meas: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """(phi_dot, theta_dot, psi_dot, h_dot, u, r) from a measurement."""
    sr, cr = math.sin(meas[M_ROLL]), math.cos(meas[M_ROLL])
    sp, cp = math.sin(meas[M_PITCH]), math.cos(meas[M_PITCH])
    phi_dot, theta_dot, psi_dot = euler_rates(sr, cr, sp, cp, meas[M_P], meas[M_Q], meas[M_R])
    u = body_forward_speed(meas[M_VN], meas[M_VE], meas[M_VD], sp, cp, math.sin(meas[M_YAW]),
                           math.cos(meas[M_YAW]))
    return phi_dot, theta_dot, psi_dot, -meas[M_VD], u, meas[M_R]


@kernel
def _start_filters(state: np.ndarray, meas: np.ndarray, yaw_rate_on: bool) -> None:
    """Start the derivative filters at the measured rates (differenced signals at 0)."""
    phi_dot, theta_dot, psi_dot, h_dot, u, r = _measured(meas)
    state[X_FILT + L_ROLL] = phi_dot
    state[X_FILT + L_PITCH] = theta_dot
    state[X_FILT + L_YAW] = psi_dot
    state[X_FILT + L_HEIGHT] = h_dot
    state[X_FILT + L_SPEED] = 0.0
    state[X_FILT + L_YAW_RATE] = 0.0
    state[X_U_PREV] = u
    state[X_R_PREV] = r
    state[X_YAW_RATE_ON] = 1.0 if yaw_rate_on else 0.0
    state[X_FRESH] = 0.0


@kernel
def _update_lowpass_gains(params: np.ndarray, state: np.ndarray, dt: float) -> None:
    """Recompute the filters' blend factors when dt or a cut-off changed (exp is costly)."""
    same = state[X_LP_DT] == dt
    for f in range(N_FILTERS):
        same = same and state[X_LP_CUTOFF + f] == params[P_CUTOFF + f]
    if not same:
        state[X_LP_DT] = dt
        for f in range(N_FILTERS):
            state[X_LP_CUTOFF + f] = params[P_CUTOFF + f]
            state[X_LP_GAIN + f] = lowpass_gain(params[P_CUTOFF + f], dt)


@kernel
def _filtered(state: np.ndarray, loop: int, raw: float) -> None:
    """One step of the loop's first-order derivative filter (gains from _update_lowpass_gains)."""
    state[X_FILT + loop] += state[X_LP_GAIN + LOOP_FILTER[loop]] * (raw - state[X_FILT + loop])


@kernel
def _errors(meas: np.ndarray, setp: np.ndarray,
            u: float) -> tuple[float, float, float, float, float, float]:
    """Errors (roll, pitch, yaw wrapped to +-pi, speed, height, yaw rate or 0 when off)."""
    yaw_rate_error = 0.0 if math.isnan(setp[S_YAW_RATE]) else setp[S_YAW_RATE] - meas[M_R]
    return (setp[S_ROLL] - meas[M_ROLL], setp[S_PITCH] - meas[M_PITCH],
            wrap_angle(setp[S_YAW] - meas[M_YAW]), setp[S_U] - u, setp[S_HEIGHT] + meas[M_DOWN],
            yaw_rate_error)


@kernel
def _pd_part(params: np.ndarray, state: np.ndarray, loop: int, error: float) -> float:
    """kP*e - kD*d(meas)/dt of a loop, with its current filtered derivative."""
    return _gain(params, loop, T_P) * error - _gain(params, loop, T_D) * state[X_FILT + loop]


@kernel
def _output(params: np.ndarray, state: np.ndarray, loop: int, error: float) -> float:
    """Loop output kP*e + i - kD*d(meas)/dt [N per thruster]; stores error and output."""
    out = _pd_part(params, state, loop, error) + state[X_ITERM + loop]
    state[X_ERR + loop] = error
    state[X_OUT + loop] = out
    return out


@kernel
def _set_iterm(params: np.ndarray, state: np.ndarray, loop: int, value: float) -> None:
    limit = params[P_THRUST_MAX]
    state[X_ITERM + loop] = min(max(value, -limit), limit)


@kernel
def _winds_up(state: np.ndarray, loop: int, delta: float) -> bool:
    """True when adding `delta` to the loop's output pushes a saturated thruster further."""
    axis = LOOP_AXIS[loop]
    for i in range(N_THRUSTERS):
        excess = state[X_EXCESS + 2 * i + axis]
        if abs(excess) > _EXCESS_TOL and excess * LOOP_SIGN[loop, i] * delta > 0.0:
            return True
    return False


@kernel
def _integrate(params: np.ndarray, state: np.ndarray, loop: int, dt: float) -> None:
    """One conditional-integration step of a loop's i-term (anti-windup)."""
    delta = _gain(params, loop, T_I) * state[X_ERR + loop] * dt
    if delta != 0.0 and not _winds_up(state, loop, delta):
        _set_iterm(params, state, loop, state[X_ITERM + loop] + delta)


@kernel
def llc_step(params: np.ndarray, state: np.ndarray, meas: np.ndarray, setp: np.ndarray,
             dt: float, cmd_out: np.ndarray) -> None:
    """One LLC tick: measurement and setpoints in, thrust and servo commands out (cmd_out)."""
    yaw_rate_on = not math.isnan(setp[S_YAW_RATE])
    if state[X_FRESH] != 0.0:
        _start_filters(state, meas, yaw_rate_on)
    phi_dot, theta_dot, psi_dot, h_dot, u, r = _measured(meas)
    u_dot = (u - state[X_U_PREV]) / dt
    r_dot = (r - state[X_R_PREV]) / dt
    state[X_U_PREV] = u
    state[X_R_PREV] = r
    _update_lowpass_gains(params, state, dt)
    _filtered(state, L_ROLL, phi_dot)
    _filtered(state, L_PITCH, theta_dot)
    _filtered(state, L_YAW, psi_dot)
    _filtered(state, L_SPEED, u_dot)
    _filtered(state, L_HEIGHT, h_dot)
    _filtered(state, L_YAW_RATE, r_dot)

    e_roll, e_pitch, e_yaw, e_speed, e_height, e_rate = _errors(meas, setp, u)
    yaw_loop = L_YAW_RATE if yaw_rate_on else L_YAW
    if yaw_rate_on != (state[X_YAW_RATE_ON] != 0.0):
        old_loop = L_YAW if yaw_rate_on else L_YAW_RATE
        error = e_rate if yaw_rate_on else e_yaw
        if _gain(params, yaw_loop, T_I) > 0.0:
            _set_iterm(params, state, yaw_loop,
                       state[X_OUT + old_loop] - _pd_part(params, state, yaw_loop, error))
        state[X_YAW_RATE_ON] = 1.0 if yaw_rate_on else 0.0
    o_roll = _output(params, state, L_ROLL, e_roll)
    o_pitch = _output(params, state, L_PITCH, e_pitch)
    o_yaw = _output(params, state, L_YAW, e_yaw)
    o_rate = _output(params, state, L_YAW_RATE, e_rate)
    o_speed = _output(params, state, L_SPEED, e_speed)
    o_height = _output(params, state, L_HEIGHT, e_height)
    o_x_differential = o_rate if yaw_rate_on else o_yaw

    thrust_max = params[P_THRUST_MAX]
    for i in range(N_THRUSTERS):
        fwd = forward_demand(i, o_speed, o_x_differential)
        up = up_demand(i, o_height, o_roll, o_pitch)
        thrust, alpha, fwd_done, up_done = allocate(fwd, up, thrust_max)
        cmd_out[C_THRUST + i] = thrust
        cmd_out[C_SERVO + i] = alpha
        state[X_EXCESS + 2 * i] = fwd - fwd_done
        state[X_EXCESS + 2 * i + 1] = up - up_done

    _integrate(params, state, L_ROLL, dt)
    _integrate(params, state, L_PITCH, dt)
    _integrate(params, state, yaw_loop, dt)
    _integrate(params, state, L_SPEED, dt)
    _integrate(params, state, L_HEIGHT, dt)


@kernel
def _command_share(cmd: np.ndarray, loop: int) -> float:
    """The part of a command that lies along a loop's thruster pattern [N per thruster]
    (least squares: the patterns of eq 3.1, 3.2 and analogues are orthogonal)."""
    share = 0.0
    for i in range(N_THRUSTERS):
        thrust, alpha = cmd[C_THRUST + i], cmd[C_SERVO + i]
        component = thrust * math.cos(alpha) if LOOP_AXIS[loop] == 1 else thrust * math.sin(alpha)
        share += LOOP_SIGN[loop, i] * component
    return share / N_THRUSTERS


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
    yaw_rate_on = not math.isnan(setp[S_YAW_RATE])
    _start_filters(state, meas, yaw_rate_on)
    total = 0.0
    for i in range(N_THRUSTERS):
        total += prev_cmd[C_THRUST + i]
    if total <= 0.0:
        return
    yaw_loop = L_YAW_RATE if yaw_rate_on else L_YAW
    for loop in (L_ROLL, L_PITCH, yaw_loop, L_SPEED, L_HEIGHT):
        if _gain(params, loop, T_I) > 0.0:
            share = _command_share(prev_cmd, loop)
            _set_iterm(params, state, loop, share + _gain(params, loop, T_D) * state[X_FILT + loop])


@kernel
def llc_retune(old_params: np.ndarray, new_params: np.ndarray, state: np.ndarray) -> None:
    """Bumpless gain change: shift each loop's i-term so that, at the last tick's error and
    filtered derivative, the new gains give the same output as the old ones."""
    if state[X_FRESH] != 0.0:
        return
    for loop in range(N_LOOPS):
        error = state[X_ERR + loop]
        shift = _pd_part(old_params, state, loop, error) - _pd_part(new_params, state, loop, error)
        _set_iterm(new_params, state, loop, state[X_ITERM + loop] + shift)
