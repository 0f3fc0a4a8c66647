"""One simulated flight: the airship, its sensors and the flight controller, one tick at a time.

`SimFlight.step()` is the single 50 Hz tick shared by the headless scenario runner (as fast as
the machine allows) and the server's real-time runtime: measure, control, log, advance.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from control.controller import FlightController
from control.gains import GainSet
from sim.params import load_params
from flight.compiled import LOG_FIELDS, N_ACC, fly_group
from sim.dynamics import RK4
from sim.plant import Airship, substeps
from sim.sensors import Sensors
from sim.wind import Wind


def tick_times(first: int, n: int, dt: float) -> np.ndarray:
    """The times of ticks first .. first + n - 1 [s], rounded to the nanosecond."""
    return np.round(np.arange(first, first + n) * dt, 9)


class SimFlight:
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

    def set_wind(self, speed_mps: float, from_deg: float, gust_sigma_mps: float) -> None:
        """Change the steady wind and the gust intensity from the next tick on."""
        self.airship.wind.set(speed_mps, from_deg, gust_sigma_mps)

    def measure(self, truth=None):
        """What the controller sees now (the sensor model applied to the true state)."""
        return self.sensors.measure(self.t, self.airship.truth() if truth is None else truth)

    def fly_compiled(self, n: int) -> np.ndarray:
        """n closed-loop ticks in compiled code (no events): LOG_FIELDS rows, as `step` logs
        them. The first may be the one that enters the mode."""
        engage = self.controller.begin_external_tick(self.measure(), self.t)
        ks, ship, m, sensors = self.controller.kernel_state(), self.airship, self.airship.model, self.sensors
        log = np.empty((1, n, len(LOG_FIELDS)))
        sub = substeps(self.dt)
        fly_group(n, self.t, self.dt, sub, RK4, *ship.wind.block(n * sub), ship.X, ship.A, ship.wrench,
                  ks.cmd[None], m.scalars, m.inv_mass, m.j_a, m.positions,
                  sensors.config, sensors.seed, sensors.first, sensors.state,
                  ks.params, ks.llc[None], ks.setp[None], ks.gcfg, ks.gstate[None], ks.waypoints,
                  ks.waypoint_mode, engage, np.zeros((1, N_ACC)), log)
        log[0, :, 0] = tick_times(self.ticks, n, self.dt)  # t_s, LOG_FIELDS[0]
        self.ticks += n
        self.controller.ticked_externally(float(log[0, -1, 0]))
        return log[0]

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

