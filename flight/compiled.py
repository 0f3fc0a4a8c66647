"""Closed-loop flight in compiled code: many airships (or one) between two mode changes.

Mode changes go through each airship's `FlightController` (the same code as a live flight);
between them `fly_group` steps the controller kernels and the plant for a group of airships in
one compiled loop, accumulating Monte Carlo metrics and, optionally, logging every sample.
"""

from __future__ import annotations

import math

import numpy as np

from control.guidance import guidance_step_columns, track_position
from control.kinematics import wrap_angle
from control.layout import (
    GS_DONE, GS_TARGET, GS_YT, GS_ZT, MEAS_SIZE, S_HEIGHT, S_PITCH, S_ROLL, S_U, S_YAW, S_YAW_RATE,
)
from control.llc import llc_engage_at, llc_step_columns
from accel.jit import njit
from sim.dynamics import WORK_ROWS, advance
from sim.plant import PLANT_FIELDS, measure_columns, plant_sample
from sim.sensors import sense_columns
from sim.wind import wind_at

CHUNK_S = 10.0
CAPTURE_M = 1.0  # a wayline counts as captured once both cross-track errors are within this

# Metric accumulators per airship.
A_DONE_T, A_CAPTURED, A_XT_MAX, A_XT_SUM2, A_XT_N, A_ENERGY, A_ATT_MAX, N_ACC = range(8)

# The numeric flight-log fields logged by `log_row`, in order.
LOG_FIELDS = (
    "t_s", *PLANT_FIELDS,
    "roll_d_deg", "pitch_d_deg", "yaw_d_deg", "u_d_mps", "height_d_m", "yaw_rate_d_dps",
    *(f"thrust{i}_cmd_n" for i in range(1, 5)), *(f"servo{i}_cmd_deg" for i in range(1, 5)),
    "xtrack_m", "vtrack_m", "wp_index",
)
NO_LOG = np.zeros((1, 0, len(LOG_FIELDS)))
NO_WRENCH = np.zeros((6, 0))  # the thrusters' wrench is a logged field: not computed without a log
_N_PLANT = len(PLANT_FIELDS)
_A1, _A2, _A3 = "f8[::1]", "f8[:,::1]", "f8[:,:,::1]"
FLY_GROUP_SIGNATURE = (
    f"void(i8, f8, f8, i8, i8, {_A2}, {_A3}, i8, i8, {_A2}, {_A2}, {_A2}, {_A2}, {_A1}, {_A2}, "
    f"{_A1}, {_A2}, {_A1}, i8, i8, {_A2}, {_A1}, {_A2}, {_A2}, {_A1}, {_A2}, {_A2}, b1, b1, "
    f"{_A2}, {_A3})")


@njit(cache=True, _nrt=False)
def log_row(row, t, x, act, wrench, wind, truth, setp, cmd, gstate, waypoint_mode):
    """One closed-loop sample in LOG_FIELDS order (as FlightController.sample() and
    Airship.fields() give it; NaN for a blank cell)."""
    row[0] = t
    plant_sample(x, act, wrench, wind, truth, row[1:1 + _N_PLANT])
    j = 1 + _N_PLANT
    to_deg = 180.0 / math.pi
    row[j] = setp[S_ROLL] * to_deg
    row[j + 1] = setp[S_PITCH] * to_deg
    row[j + 2] = wrap_angle(setp[S_YAW]) * to_deg
    row[j + 3] = setp[S_U]
    row[j + 4] = setp[S_HEIGHT]
    row[j + 5] = setp[S_YAW_RATE] * to_deg
    for i in range(4):
        row[j + 6 + i] = cmd[i]
        row[j + 10 + i] = cmd[4 + i] * to_deg
    nan = math.nan
    row[j + 14] = gstate[GS_YT] if waypoint_mode else nan
    row[j + 15] = gstate[GS_ZT] if waypoint_mode else nan
    row[j + 16] = gstate[GS_TARGET] if waypoint_mode else nan


@njit(cache=True, _nrt=False, error_model="numpy")
def _accumulate(accs, truth, sensing, setps, cmds, gstates, waypoint_mode, t, dt):
    """Add one tick to every airship's metric accumulators (one airship per column of each
    array), in one loop over the group's airships. The attitude and cross-track errors are the
    true ones (`truth`, the true measurement vector), whatever the sensors made of them: with
    `sensing`, the guidance's cross-track errors are the measured ones."""
    n = truth.shape[1]
    for i in range(n):
        for j in range(4):
            accs[A_ENERGY, i] += cmds[j, i] * dt
    if not waypoint_mode:
        return
    for i in range(n):
        err = max(abs(truth[6, i] - setps[S_ROLL, i]), abs(truth[7, i] - setps[S_PITCH, i]),
                  abs(wrap_angle(truth[8, i] - setps[S_YAW, i])))
        accs[A_ATT_MAX, i] = max(accs[A_ATT_MAX, i], math.degrees(err))
        flying = gstates[GS_DONE, i] == 0.0
        first_done = (gstates[GS_DONE, i] != 0.0) & math.isnan(accs[A_DONE_T, i])
        accs[A_DONE_T, i] = t if first_done else accs[A_DONE_T, i]
        yt, zt = track_position(gstates, i, truth)[1:] if sensing else (gstates[GS_YT, i], gstates[GS_ZT, i])
        on_line = flying & (gstates[GS_TARGET, i] >= 1) & (abs(yt) < CAPTURE_M) & (abs(zt) < CAPTURE_M)
        captured = (accs[A_CAPTURED, i] != 0.0) | on_line
        accs[A_CAPTURED, i] = 1.0 if captured else 0.0
        counted = captured & flying
        accs[A_XT_MAX, i] = max(accs[A_XT_MAX, i], abs(yt)) if counted else accs[A_XT_MAX, i]
        accs[A_XT_SUM2, i] += yt * yt if counted else 0.0
        accs[A_XT_N, i] += 1.0 if counted else 0.0


@njit(cache=True, _nrt=False)
def _control_tick(k, t, dt, xg, ag, wrg, wind, llc_params, llcs, setps, gcfg, gstates, waypoints,
                  waypoint_mode, engage, accs, truth, meas, cmds, log):
    """One controller tick of every airship of a group, from their true measurement vectors
    `truth` and what the sensors made of them `meas` (the same array with ideal sensors): guide,
    (engage the LLC, on the tick that enters the mode), control, accumulate and log. Every array
    holds one airship per column (also the setpoints, LLC and guidance states, and `cmds`: the
    previous commands in, this tick's out), so the dynamic guidance law and the LLC run on SIMD
    lanes; `wind` (3 x N) is the wind now, read only for the log. Compiled without reference
    counting: the per-airship views it makes would otherwise cost more than the controller."""
    if waypoint_mode:
        guidance_step_columns(gcfg, gstates, waypoints, meas, dt, setps)
    if engage and k == 0:
        for i in range(xg.shape[1]):
            llc_engage_at(llc_params, llcs, meas, setps, cmds, i)
    llc_step_columns(llc_params, llcs, meas, setps, dt, cmds)
    _accumulate(accs, truth, truth is not meas, setps, cmds, gstates, waypoint_mode, t, dt)  # meas: sensed
    if log.shape[1]:
        for i in range(xg.shape[1]):
            log_row(log[i, k], t, xg[:, i], ag[:, i], wrg[:, i], wind[:, i], truth[:, i],
                    setps[:, i], cmds[:, i], gstates[:, i], waypoint_mode)


@njit(cache=True, nogil=True)
def fly_group(n_ticks, t0, dt, sub, order, mean, gusts, phase, every, x, act, wrench, cmds, sc, inv_mass, j_a,
              positions, sensors, seed, first, sensor_state, llc_params, llcs, setps, gcfg, gstates,
              waypoints, waypoint_mode, engage, accs, log):
    """Fly a group of airships n_ticks closed-loop controller ticks from time t0 (guidance in the
    waypoint mode, LLC, plant in `sub` steps a tick of the integrator `order`), accumulating
    metrics into `accs` and logging into `log` (N x n_ticks x LOG_FIELDS, or NO_LOG), in the
    calling thread and without the GIL. With `engage` the first tick is the one that enters the
    mode (FlightController.begin_external_tick said so): the LLC engages from `cmds`, the
    previous command. The controllers see the airships through `sim.sensors.sense_columns` with
    the sensor model `sensors`, for runs first.. of seed `seed`, and their `sensor_state`
    (STATE_SIZE x N, kept from call to call); with NO_SENSORS they see the true state.

    Plant arrays hold one airship per column (sim.dynamics), controller arrays one per row
    (`cmds` N x 8: the previous commands in, the last ones out). The airships fly on
    contiguous arrays of one per column (the loops over airships vectorise only on those),
    copied from the arguments and back at the end. The wind is a `sim.wind.WindBlock` (mean,
    gusts, phase, every) from now on. `wrench` (6 x N) receives the thrusters' wrench for the
    log; without a log pass NO_WRENCH (6 x 0): it is not computed."""
    n = x.shape[1]
    xg, ag, wind = np.ascontiguousarray(x), np.ascontiguousarray(act), np.empty((3, n))
    wrg, work, meas_cols = np.ascontiguousarray(wrench), np.zeros((WORK_ROWS, n)), np.empty((MEAS_SIZE, n))
    sensing = sensors.shape[0] > 0
    truth_cols = np.empty((MEAS_SIZE, n)) if sensing else meas_cols  # ideal: they see the truth
    cmd_cols, llc_cols = np.ascontiguousarray(cmds.T), np.ascontiguousarray(llcs.T)
    setp_cols, gstate_cols = np.ascontiguousarray(setps.T), np.ascontiguousarray(gstates.T)
    acc_cols = np.ascontiguousarray(accs.T)
    for k in range(n_ticks):
        t = t0 + k * dt
        if log.shape[1]:
            wind_at(mean, gusts, phase, every, k * sub, wind)
        measure_columns(xg, truth_cols)
        if sensing:
            sense_columns(sensors, seed, first, t, truth_cols, sensor_state, meas_cols)
        _control_tick(k, t, dt, xg, ag, wrg, wind, llc_params, llc_cols, setp_cols, gcfg, gstate_cols,
                      waypoints, waypoint_mode, engage, acc_cols, truth_cols, meas_cols, cmd_cols, log)
        advance(xg, ag, cmd_cols, dt / sub, sub, order, mean, gusts, phase + k * sub, every, sc, inv_mass,
                j_a, positions, work, wrg)
    x[:, :] = xg
    act[:, :] = ag
    wrench[:, :] = wrg
    cmds[:, :] = cmd_cols.T
    llcs[:, :] = llc_cols.T
    setps[:, :] = setp_cols.T
    gstates[:, :] = gstate_cols.T
    accs[:, :] = acc_cols.T
