"""Flight in compiled code: many airships (or one) between two mode changes, in any mode.

Mode changes go through each airship's `FlightController` (the same code as a live flight);
between them `fly_group` steps the controller kernels (or, in the idle, manual and frozen modes,
holds the command) and the plant for a group of airships in one compiled loop, keeping the
frozen mode's command history, accumulating Monte Carlo metrics and, optionally, logging every
sample. Its arguments are a few named records: the drive (clock, integrator, mode), the wind,
the plant state, the model, the sensors, the controller state and the log.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from accel.jit import njit
from accel.numba_internals import NO_REFCOUNT
from control.controller import ControllerState
from control.guidance import guidance_step_columns, track_position
from control.kinematics import wrap_angle
from control.layout import (
    GS_DONE,
    GS_HOVER,
    GS_TARGET,
    GS_YT,
    GS_ZT,
    MEAS_SIZE,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    S_YAW_RATE,
)
from control.llc import llc_engage_at, llc_step_columns
from sim.dynamics import WORK_ROWS, Model, PlantState, advance
from sim.plant import PLANT_FIELDS, measure_columns, plant_sample
from sim.sensors import SensorState, sense_columns
from sim.wind import WindBlock, wind_at

CHUNK_S = 10.0
CAPTURE_M = 1.0  # a wayline counts as captured once both cross-track errors are within this

# What the controller does in a chunk: hold a command (idle, manual, frozen), or run the LLC on
# the operator's setpoints (closed_loop) or on the guidance's (waypoint).
HELD, CLOSED_LOOP, WAYPOINT = 0, 1, 2
KERNEL_MODES = {"idle": HELD, "manual": HELD, "frozen": HELD, "closed_loop": CLOSED_LOOP, "waypoint": WAYPOINT}

# Metric accumulators per airship.
A_DONE_T, A_CAPTURED, A_XT_MAX, A_XT_SUM2, A_XT_N, A_ENERGY, A_ATT_MAX, N_ACC = range(8)

# The numeric flight-log fields logged by `log_row`, in order.
LOG_FIELDS = (
    "t_s", *PLANT_FIELDS,
    "roll_d_deg", "pitch_d_deg", "yaw_d_deg", "u_d_mps", "height_d_m", "yaw_rate_d_dps",
    *(f"thrust{i}_cmd_n" for i in range(1, 5)), *(f"servo{i}_cmd_deg" for i in range(1, 5)),
    "xtrack_m", "vtrack_m", "wp_index",
)
_N_PLANT = len(PLANT_FIELDS)


class Drive(NamedTuple):
    """What drives a chunk: `n_ticks` controller ticks of `dt` from time `t0`, each `sub` plant
    steps of the integrator `order` (sim.dynamics.RK4 or MIDPOINT), in the kernel mode `mode`
    (HELD, CLOSED_LOOP, WAYPOINT). With `engage` the first tick is the one that enters a
    closed-loop mode (FlightController.begin_external_tick said so): the LLC engages from the
    previous command."""

    n_ticks: int
    t0: float
    dt: float
    sub: int
    order: int
    mode: int
    engage: bool


class FlightLog(NamedTuple):
    """What a chunk leaves besides the state: the metric accumulators (N x N_ACC) and the logged
    samples (N x n_ticks x LOG_FIELDS, or NO_LOG_ROWS: nothing logged)."""

    accs: np.ndarray
    rows: np.ndarray


NO_LOG_ROWS = np.zeros((1, 0, len(LOG_FIELDS)))
NO_WRENCH = np.zeros((6, 0))  # the thrusters' wrench is a logged field: not computed without a log
NO_HISTORY = (np.zeros((1, 0)), np.zeros((1, 0, 8)), np.zeros(1, dtype=np.int64))  # no frozen-mode history kept


class _Lanes(NamedTuple):
    """The per-airship controller arrays of `ControllerState` and the accumulators, transposed
    to one airship per column: the loops over airships run on SIMD lanes on those."""

    llc: np.ndarray
    setp: np.ndarray
    gstate: np.ndarray
    cmd: np.ndarray
    held: np.ndarray
    accs: np.ndarray


@njit(cache=True, **NO_REFCOUNT)
def log_row(row, t, x, act, wrench, wind, truth, setp, cmd, gstate, closed, waypoint_mode):
    """One sample in LOG_FIELDS order (as FlightController.sample() and Airship.fields() give
    it; NaN for a blank cell: the setpoints outside the closed-loop modes, the track outside
    the waypoint mode)."""
    row[0] = t
    plant_sample(x, act, wrench, wind, truth, row[1:1 + _N_PLANT])
    j = 1 + _N_PLANT
    to_deg = 180.0 / math.pi
    nan = math.nan
    row[j] = setp[S_ROLL] * to_deg if closed else nan
    row[j + 1] = setp[S_PITCH] * to_deg if closed else nan
    row[j + 2] = wrap_angle(setp[S_YAW]) * to_deg if closed else nan
    row[j + 3] = setp[S_U] if closed else nan
    row[j + 4] = setp[S_HEIGHT] if closed else nan
    row[j + 5] = setp[S_YAW_RATE] * to_deg if closed else nan
    for i in range(4):
        row[j + 6 + i] = cmd[i]
        row[j + 10 + i] = cmd[4 + i] * to_deg
    row[j + 14] = gstate[GS_YT] if waypoint_mode else nan
    row[j + 15] = gstate[GS_ZT] if waypoint_mode else nan
    row[j + 16] = gstate[GS_TARGET] if waypoint_mode else nan


@njit(cache=True, **NO_REFCOUNT, error_model="numpy")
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
        flying = gstates[GS_HOVER, i] == 0.0  # not on a wayline in a hold or after a breach either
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


@njit(cache=True, **NO_REFCOUNT)
def _remember(ctl, cmds, t):
    """Push every airship's command at time t into its frozen-mode history (if it keeps one)."""
    if ctl.history_t.shape[1] == 0:
        return
    size = ctl.history_t.shape[1]
    for i in range(cmds.shape[1]):
        slot = ctl.history_next[i]
        ctl.history_t[i, slot] = t
        for j in range(cmds.shape[0]):
            ctl.history_cmd[i, slot, j] = cmds[j, i]
        ctl.history_next[i] = (slot + 1) % size


@njit(cache=True, **NO_REFCOUNT)
def _control_tick(k, t, drive, plant, wind, ctl, lanes, truth, meas, log):
    """One controller tick of every airship of a group at time t, from their true measurement
    vectors `truth` and what the sensors made of them `meas` (the same array with ideal
    sensors): guide, (engage the LLC, on the tick that enters the mode), control (or hold the
    command), remember the command, accumulate and log. `plant` and `lanes` hold one airship per
    column, so the dynamic guidance law and the LLC run on SIMD lanes; `wind` (3 x N) is the
    wind now, read only for the log. Compiled without reference counting: the per-airship views
    it makes would otherwise cost more than the controller."""
    closed, waypoint_mode = drive.mode != HELD, drive.mode == WAYPOINT
    if not closed:
        for j in range(lanes.cmd.shape[0]):
            for i in range(lanes.cmd.shape[1]):
                lanes.cmd[j, i] = lanes.held[j, i]
    else:
        if waypoint_mode:
            guidance_step_columns(ctl.gcfg, lanes.gstate, ctl.waypoints, meas, drive.dt, lanes.setp)
        if drive.engage and k == 0:
            for i in range(plant.x.shape[1]):
                llc_engage_at(ctl.params, lanes.llc, meas, lanes.setp, lanes.cmd, i)
        llc_step_columns(ctl.params, lanes.llc, meas, lanes.setp, drive.dt, lanes.cmd)
    _remember(ctl, lanes.cmd, t)
    _accumulate(lanes.accs, truth, truth is not meas, lanes.setp, lanes.cmd, lanes.gstate, waypoint_mode, t,
                drive.dt)  # meas: sensed
    if log.rows.shape[1]:
        for i in range(plant.x.shape[1]):
            log_row(log.rows[i, k], t, plant.x[:, i], plant.act[:, i], plant.wrench[:, i], wind[:, i],
                    truth[:, i], lanes.setp[:, i], lanes.cmd[:, i], lanes.gstate[:, i], closed, waypoint_mode)


@njit(cache=True, nogil=True)
def fly_group(drive, wind, plant, model, sensors, ctl, log):
    """Fly a group of airships `drive.n_ticks` controller ticks (`Drive`) in `wind` (a
    `sim.wind.WindBlock` from now on) from their `plant` state (`sim.dynamics.PlantState`; its
    wrench receives the thrusters' wrench for the log, unless it has no columns) with the
    `model`, their controllers seeing them through the `sensors` (`sim.sensors.SensorState`;
    with NO_SENSORS the true state), in the calling thread and without the GIL. The controller
    state `ctl` (`ControllerState`) and the log `log` (`FlightLog`) are updated in place.

    The airships fly on contiguous arrays of one per column (the loops over airships vectorise
    only on those), copied from the arguments and back at the end."""
    n = plant.x.shape[1]
    cols = PlantState(np.ascontiguousarray(plant.x), np.ascontiguousarray(plant.act),
                      np.ascontiguousarray(plant.wrench))
    lanes = _Lanes(np.ascontiguousarray(ctl.llc.T), np.ascontiguousarray(ctl.setp.T),
                   np.ascontiguousarray(ctl.gstate.T), np.ascontiguousarray(ctl.cmd.T),
                   np.ascontiguousarray(ctl.held.T), np.ascontiguousarray(log.accs.T))
    wind_now, work, meas_cols = np.empty((3, n)), np.zeros((WORK_ROWS, n)), np.empty((MEAS_SIZE, n))
    sensing = sensors.config.shape[0] > 0
    truth_cols = np.empty((MEAS_SIZE, n)) if sensing else meas_cols  # ideal: they see the truth
    for k in range(drive.n_ticks):
        t = drive.t0 + k * drive.dt
        if log.rows.shape[1]:
            wind_at(wind.mean, wind.gusts, wind.phase, wind.every, k * drive.sub, wind_now)
        measure_columns(cols.x, truth_cols)
        if sensing:
            sense_columns(sensors.config, sensors.seed, sensors.first, t, truth_cols, sensors.state, meas_cols)
        _control_tick(k, t, drive, cols, wind_now, ctl, lanes, truth_cols, meas_cols, log)
        advance(cols, lanes.cmd, drive.dt / drive.sub, drive.sub, drive.order,
                WindBlock(wind.mean, wind.gusts, wind.phase + k * drive.sub, wind.every), model, work)
    plant.x[:, :] = cols.x
    plant.act[:, :] = cols.act
    plant.wrench[:, :] = cols.wrench
    ctl.cmd[:, :] = lanes.cmd.T
    ctl.llc[:, :] = lanes.llc.T
    ctl.setp[:, :] = lanes.setp.T
    ctl.gstate[:, :] = lanes.gstate.T
    log.accs[:, :] = lanes.accs.T


def fly_group_signature():
    """The ahead-of-time signature of `fly_group`, typed from the records as the flights pass
    them (numba's typeof of each field: C-ordered float64 arrays, int64 and float64 numbers)."""
    from accel.jit import numba
    from sim.sensors import NO_SENSORS

    a1, a2, a3 = np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1, 1))
    records = (Drive(1, 0.0, 0.02, 2, 4, HELD, False), WindBlock(a2, a3, 0, 1), PlantState(a2, a2, a2),
               Model(a1, a2, a1, a2), SensorState(NO_SENSORS, 0, 0, a2),
               ControllerState(a1, a2, a2, a1, a2, a2, a2, a2, a2, a3, np.zeros(1, dtype=np.int64)),
               FlightLog(a2, a3))
    return numba().core.types.void(*(numba().typeof(r) for r in records))
