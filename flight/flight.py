"""One simulated flight: the airship, its sensors and the flight controller.

`Flight.step()` is the single 50 Hz tick of the server's real-time runtime and the SITL:
measure, control, log, advance. `Flight.fly_compiled(n)` flies n ticks in compiled code in any
mode, logging the same samples; the headless scenario runner flies that way. `Flight.command`
is the one way a mode is commanded (`flight.modes.command_mode`).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from control.controller import ControllerState, FlightController
from control.gains import GainSet
from flight.compiled import KERNEL_MODES, LOG_FIELDS, N_ACC, Drive, FlightLog, fly_group
from flight.modes import command_mode
from sim.dynamics import RK4
from sim.params import load_params
from sim.plant import Airship, substeps
from sim.sensors import Sensors
from sim.wind import Wind


def tick_times(first: int, n: int, dt: float) -> np.ndarray:
    """The times of ticks first .. first + n - 1 [s], rounded to the nanosecond."""
    return np.round(np.arange(first, first + n) * dt, 9)


class Flight:
    """A simulated airship + the controller suite, advanced one controller tick per `step()`."""

    def __init__(self, *, preset: str = "mk2", params: Mapping[str, Any] | None = None,
                 gains: Mapping[str, Any] | None = None, wind_speed_mps: float = 0.0,
                 wind_from_deg: float = 0.0, gust_sigma_mps: float = 0.0, sensors: str = "ideal",
                 seed: int = 0, initial: Mapping[str, float] | None = None, dt: float = 0.02) -> None:
        self.params = load_params(preset, params)
        self.dt = dt
        self.ticks = 0  # controller ticks flown: the clock is ticks * dt, never a running sum
        wind = Wind(wind_speed_mps, wind_from_deg, gust_sigma_mps, seed=seed,
                    step_s=dt / substeps(dt))  # the physics step: the gusts' clock
        self.airship = Airship(self.params, wind, initial)
        self.sensors = Sensors(sensors, seed)
        gain_set = GainSet.preset().updated(gains or {})
        self.controller = FlightController(gain_set, thrust_max_n=self.params.thrust_max, dt_s=dt)

    @property
    def t(self) -> float:
        """Time of the next tick [s]: on the tick grid, rounded to the nanosecond, so that a log's
        t_s is 0.94, not 0.9400000000000001, and a time filter finds its tick."""
        return float(tick_times(self.ticks, 1, self.dt)[0])

    def command(self, mode: str, **options: Any) -> None:
        """Enter `mode` at the next tick (`flight.modes.command_mode`'s options)."""
        command_mode(self.controller, mode, self.t, **options)

    def set_wind(self, speed_mps: float, from_deg: float, gust_sigma_mps: float) -> None:
        """Change the steady wind and the gust intensity from the next tick on."""
        self.airship.wind.set(speed_mps, from_deg, gust_sigma_mps)

    def measure(self, truth=None):
        """What the controller sees now (the sensor model applied to the true state)."""
        return self.sensors.measure(self.t, self.airship.truth() if truth is None else truth)

    def fly_compiled(self, n: int) -> np.ndarray:
        """n ticks in compiled code in the controller's mode (of the events only a geofence
        breach, at its tick): LOG_FIELDS rows, as `step` logs them. The first may be the one that
        enters the mode."""
        engage = self.controller.begin_external_tick(self.measure(), self.t)
        ks, ship = self.controller.kernel_state(), self.airship
        sub = substeps(self.dt)
        ctl = ControllerState(ks.params, ks.llc[None], ks.setp[None], ks.gcfg, ks.gstate[None], ks.waypoints,
                              ks.cmd[None], ks.held[None], ks.history_t[None], ks.history_cmd[None],
                              ks.history_next)
        log = FlightLog(np.zeros((1, N_ACC)), np.empty((1, n, len(LOG_FIELDS))))
        drive = Drive(n, self.t, self.dt, sub, RK4, KERNEL_MODES[self.controller.mode], engage)
        fly_group(drive, ship.wind.block(n * sub), ship.plant, ship.model, self.sensors.record(), ctl, log)
        log.rows[0, :, 0] = tick_times(self.ticks, n, self.dt)  # t_s, LOG_FIELDS[0]
        self.ticks += n
        self.controller.ticked_externally(float(log.rows[0, -1, 0]))
        return log.rows[0]

    def step(self) -> dict[str, Any]:
        """One tick: the sample at the current time, then the airship advanced by dt under it."""
        truth = self.airship.truth()
        cmd = self.controller.tick(self.measure(truth), self.t)
        row: dict[str, Any] = {"t_s": self.t, **self.airship.fields(truth), **self.controller.sample()}
        row["battery_cpu_v"] = row["battery_motor_v"] = None
        row["gps_sats"] = self.sensors.satellites
        self.airship.advance(cmd, self.dt)
        self.ticks += 1
        return row
