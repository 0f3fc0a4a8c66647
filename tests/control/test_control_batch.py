"""The kernels run inside another numba loop over N airships (the Monte Carlo use) and give
the same numbers as the Python-driven controller."""

import numpy as np
from numba import njit

from control.controller import FlightController
from control.gains import GainSet
from control.guidance import GuidanceConfig, checked_waypoints, guidance_initial_state, guidance_step
from control.layout import CMD_SIZE, SETP_SIZE
from control.llc import llc_engage, llc_initial_state, llc_step
from control_testkit import DT, meas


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
