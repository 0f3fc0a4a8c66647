"""The kernels run inside another numba loop over N airships (the Monte Carlo use) and give
the same numbers as the Python-driven controller; their column forms (airships as columns)
give each airship the same numbers as the one-airship kernels."""

import numpy as np
from control_testkit import DT, meas

from accel.jit import njit
from control.controller import FlightController
from control.gains import GainSet
from control.guidance import (
    GuidanceConfig,
    checked_waypoints,
    guidance_initial_state,
    guidance_step,
    guidance_step_columns,
)
from control.layout import CMD_SIZE, GS_DONE, GS_TARGET, P_THRUST_MAX, S_YAW_RATE, SETP_SIZE
from control.llc import llc_engage, llc_initial_state, llc_step, llc_step_columns


@njit(cache=True)
def fly_batch(params, llc_states, gcfg, gstates, waypoints, meas_rows, ticks, cmds):
    setp = np.zeros(SETP_SIZE)
    for k in range(meas_rows.shape[0]):
        for _ in range(ticks):
            guidance_step(gcfg, gstates[k], waypoints, meas_rows[k], DT, setp)
            llc_step(params, llc_states[k], meas_rows[k], setp, DT, cmds[k])


def test_kernels_in_a_jitted_batch_loop_match_the_flight_controller():
    wps = checked_waypoints([[0, 0, -4], [0, 40, -6], [40, 40, -3]])
    rows = np.array([meas(north=1.0, east=3.0, height=4.5, ve=0.8, yaw=1.2),
                     meas(north=-2.0, east=10.0, height=3.0, vn=0.3, vd=0.1, yaw=2.0, r=0.05),
                     meas(north=0.5, east=20.0, height=5.5, ve=1.1, pitch=0.05, q=-0.01)])
    params = GainSet.preset().to_params()
    gcfg = GuidanceConfig().to_array()
    n = rows.shape[0]
    llc = np.tile(llc_initial_state(params), (n, 1))
    hover_cmd = np.array([1.7275] * 4 + [0.0] * 4)
    for k in range(n):  # from a hovering previous command, as the controller does
        llc_engage(params, llc[k], rows[k], np.full(SETP_SIZE, np.nan), hover_cmd)
    gst = np.tile(guidance_initial_state(), (n, 1))
    cmds = np.zeros((n, CMD_SIZE))
    fly_batch(params, llc, gcfg, gst, wps, rows, 25, cmds)
    for k in range(n):
        fc = FlightController()
        fc.manual([1.7275] * 4, [0.0] * 4, t=0.0)
        fc.tick(rows[k], 0.0)
        fc.waypoint(wps, t=0.0)
        for i in range(25):
            cmd = fc.tick(rows[k], (i + 1) * DT)
        np.testing.assert_allclose(cmds[k], cmd, rtol=0, atol=1e-12)
        assert np.any(cmd != cmds[(k + 1) % n])  # the airships really differ


def test_the_column_kernels_give_each_airship_its_own_flight_bit_for_bit():
    """llc_step_columns and guidance_step_columns (airships as columns, on SIMD lanes) against
    the one-airship kernels, over ticks that cross their rare events: the first tick, a wayline
    switch, the end of the waylines, a yaw-rate setpoint coming and going, saturation."""
    rng = np.random.default_rng(7)
    n, ticks = 37, 60  # not a multiple of the SIMD width: the loops' remainders run too
    wps = checked_waypoints([[0, 0, -4], [0, 3, -5], [3, 3, -3]])
    params = GainSet.preset().to_params(thrust_max_n=2.0)  # low enough to saturate
    gcfg = GuidanceConfig().to_array()
    meas_rows = np.array([meas(north=rng.uniform(-1, 4), east=rng.uniform(-1, 4), height=rng.uniform(2, 6),
                               vn=rng.uniform(-1, 1), ve=rng.uniform(-1, 1), vd=rng.uniform(-0.2, 0.2),
                               roll=rng.uniform(-0.2, 0.2), pitch=rng.uniform(-0.3, 0.3),
                               yaw=rng.uniform(-3, 3), r=rng.uniform(-0.3, 0.3)) for _ in range(n)])
    llc_rows, g_rows = np.tile(llc_initial_state(params), (n, 1)), np.tile(guidance_initial_state(), (n, 1))
    setp_rows, cmd_rows = np.zeros((n, SETP_SIZE)), np.zeros((n, CMD_SIZE))
    llc_cols, g_cols, setp_cols, cmd_cols = llc_rows.T.copy(), g_rows.T.copy(), setp_rows.T.copy(), cmd_rows.T.copy()
    for k in range(ticks):
        drift = meas_rows + 0.02 * k * np.r_[1.0, 1.0, -0.1, np.zeros(9)]  # along the waylines
        for i in range(n):
            guidance_step(gcfg, g_rows[i], wps, drift[i], DT, setp_rows[i])
        guidance_step_columns(gcfg, g_cols, wps, drift.T.copy(), DT, setp_cols)
        setp_rows[::5, S_YAW_RATE] = setp_cols[S_YAW_RATE, ::5] = 0.4 if 20 <= k < 40 else np.nan
        for i in range(n):
            llc_step(params, llc_rows[i], drift[i], setp_rows[i], DT, cmd_rows[i])
        llc_step_columns(params, llc_cols, drift.T.copy(), setp_cols, DT, cmd_cols)
    assert np.array_equal(g_rows, g_cols.T, equal_nan=True) and np.array_equal(setp_rows, setp_cols.T, equal_nan=True)
    assert np.array_equal(llc_rows, llc_cols.T) and np.array_equal(cmd_rows, cmd_cols.T)
    assert len(np.unique(g_rows[:, GS_TARGET])) > 1 and np.any(g_rows[:, GS_DONE] == 1)
    assert np.any(cmd_rows[:, :4] == params[P_THRUST_MAX])  # some thrusters saturated
