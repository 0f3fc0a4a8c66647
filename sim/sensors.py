"""What the flight software sees: the sensor models of sec 4.1.4.

`ideal` passes the true state through. `dgps` is the Stinger Dome set-up: IMU at 20 Hz and
differential GPS (centimetre-level, 10 solutions/s) for position, velocity and height. `sgps`
is the outdoor set-up: IMU at 20 Hz, single GPS (metre-level, a slowly wandering error) at 5 Hz
and the sonar for height below about 6 m; after 5 successive sonar readings beyond 6 m the
height switches to GPS, and back to the sonar at the next reading in range (sec 4.1.4.3).
Each output is held between its sensor's updates. The measurement vector is the controller's
input layout: north, east, down, vn, ve, vd, roll, pitch, yaw, p, q, r (SI, rad).

`sense_columns` measures many airships at once, one per column (the compiled flight loop runs
it); `Sensors` holds the sensors of one airship or of a group. The noise is counter-based: each
normal draw is a hash of the airship's key (the seed and its run number), the sensor, the
update's number and the component, so it depends on nothing else: not on how the airships are
grouped, nor on the ticks at which nobody measured. An update is due when a sensor's clock,
t times its rate, has passed an integer since the last one; the GPS wander (Gauss-Markov)
decays over however many updates were missed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from accel.jit import njit
from sim.noise import SENSOR_STREAM, normal_pair, stream_key

SENSOR_MODELS = ("ideal", "sgps", "dgps")
SONAR_RANGE_M = 6.0
SONAR_OUTLIERS = 5
SONAR_RATE_HZ = 10.0


@dataclass(frozen=True)
class GpsSpec:
    rate_hz: float
    white_m: float  # white position noise, rms
    wander_m: float  # Gauss-Markov position error, rms (horizontal; 1.5x vertical)
    wander_tau_s: float
    velocity_mps: float  # white velocity noise, rms
    satellites: int


GPS = {
    "sgps": GpsSpec(rate_hz=5.0, white_m=0.3, wander_m=1.0, wander_tau_s=60.0, velocity_mps=0.1, satellites=8),
    "dgps": GpsSpec(rate_hz=10.0, white_m=0.02, wander_m=0.0, wander_tau_s=60.0, velocity_mps=0.02, satellites=11),
}
IMU_RATE_HZ = 20.0
IMU_ATTITUDE_RAD = math.radians(0.3)  # 3DM-GX3-25 attitude noise, rms
IMU_YAW_RAD = math.radians(0.5)
IMU_RATE_RAD_S = math.radians(0.2)
SONAR_NOISE_M = 0.02

# The layout of a sensor model's configuration (`sensor_config`), SI units.
(K_IMU_RATE, K_ATTITUDE, K_YAW, K_GYRO, K_GPS_RATE, K_WHITE, K_WANDER, K_WANDER_TAU, K_VELOCITY,
 K_SONAR, K_SONAR_RATE, K_SONAR_NOISE, K_SONAR_RANGE, K_SONAR_OUTLIERS, CONFIG_SIZE) = range(15)
# The rows of an airship's sensor state (`sensor_state`): the held measurement, the GPS wander
# (N, E, D), the GPS's down, the sonar's height (NaN: none in range), the count of successive
# sonar outliers, and the number of each sensor's last update (-1: none yet).
Z_OUT, Z_WANDER, Z_GPS_DOWN, Z_SONAR, Z_OUTLIERS, Z_IMU_N, Z_GPS_N, Z_SONAR_N = 0, 12, 15, 16, 17, 18, 19, 20
STATE_SIZE = 21
NO_SENSORS = np.zeros(0)  # the configuration of ideal sensors: `sense_columns` is not called
_IMU, _GPS, _SONAR = 0, 1, 2  # the sensors, in the noise counter


def sensor_config(model: str) -> np.ndarray:
    """The configuration array of a noisy sensor model ("sgps" or "dgps") for `sense_columns`;
    NO_SENSORS for "ideal"."""
    if model not in SENSOR_MODELS:
        raise ValueError(f"sensors: unknown model {model!r} (known: {', '.join(SENSOR_MODELS)})")
    if model == "ideal":
        return NO_SENSORS
    spec, cfg = GPS[model], np.zeros(CONFIG_SIZE)
    cfg[K_IMU_RATE], cfg[K_ATTITUDE], cfg[K_YAW] = IMU_RATE_HZ, IMU_ATTITUDE_RAD, IMU_YAW_RAD
    cfg[K_GYRO] = IMU_RATE_RAD_S
    cfg[K_GPS_RATE], cfg[K_WHITE], cfg[K_WANDER] = spec.rate_hz, spec.white_m, spec.wander_m
    cfg[K_WANDER_TAU], cfg[K_VELOCITY] = spec.wander_tau_s, spec.velocity_mps
    cfg[K_SONAR] = 1.0 if model == "sgps" else 0.0
    cfg[K_SONAR_RATE], cfg[K_SONAR_NOISE] = SONAR_RATE_HZ, SONAR_NOISE_M
    cfg[K_SONAR_RANGE], cfg[K_SONAR_OUTLIERS] = SONAR_RANGE_M, SONAR_OUTLIERS
    return cfg


def sensor_state(n: int) -> np.ndarray:
    """The sensor state of n airships before their first measurement (STATE_SIZE x n)."""
    state = np.zeros((STATE_SIZE, n))
    state[Z_SONAR] = math.nan
    state[Z_IMU_N:Z_SONAR_N + 1] = -1.0
    return state


@njit(cache=True, inline="always", error_model="numpy")
def _normals(key, sensor: int, update: float, pair: int) -> tuple[float, float]:
    """Two independent standard normal draws, numbered (sensor, update, pair) in the stream of
    `key`."""
    return normal_pair(key, (int(update) * 4 + sensor) * 8 + pair)


@njit(cache=True, inline="always", error_model="numpy")
def _due(t: float, rate: float, last: float) -> tuple[bool, float]:
    """Whether a sensor at `rate` that last updated at number `last` updates at time t, and
    the number of that update (its clock t * rate passed an integer; 1e-9 for float error)."""
    number = math.floor(t * rate + 1e-9)
    return number > last, number


@njit(cache=True, error_model="numpy")
def sense_columns(cfg, seed, first, t, truth, state, out) -> None:
    """What the flight software of each airship sees at time t: `truth` (12 x N, one airship per
    column, the true measurement vector) through the sensor model `cfg` (`sensor_config`),
    into `out` (12 x N). `state` (STATE_SIZE x N, `sensor_state`) holds each airship's held
    outputs and sensor states; the airship of column i is run `first + i` of seed `seed`.
    Measuring twice at the same t gives the same result."""
    step_decay = math.exp(-1.0 / (cfg[K_GPS_RATE] * cfg[K_WANDER_TAU]))
    attitude = (cfg[K_ATTITUDE], cfg[K_ATTITUDE], cfg[K_YAW])
    for i in range(truth.shape[1]):
        key = stream_key(seed, first + i, SENSOR_STREAM)
        imu_due, imu_n = _due(t, cfg[K_IMU_RATE], state[Z_IMU_N, i])
        if imu_due:
            for j in range(3):
                n_angle, n_rate = _normals(key, _IMU, imu_n, j)
                state[Z_OUT + 6 + j, i] = truth[6 + j, i] + n_angle * attitude[j]
                state[Z_OUT + 9 + j, i] = truth[9 + j, i] + n_rate * cfg[K_GYRO]
            state[Z_IMU_N, i] = imu_n
        gps_due, gps_n = _due(t, cfg[K_GPS_RATE], state[Z_GPS_N, i])
        if gps_due:
            missed = gps_n - state[Z_GPS_N, i] if state[Z_GPS_N, i] >= 0.0 else 1.0
            decay = step_decay ** missed
            drive = cfg[K_WANDER] * math.sqrt(1.0 - decay * decay)
            for j in range(3):
                n_wander, n_white = _normals(key, _GPS, gps_n, j)
                n_velocity = _normals(key, _GPS, gps_n, 3 + j)[0]
                wander = decay * state[Z_WANDER + j, i] + drive * (1.5 if j == 2 else 1.0) * n_wander
                state[Z_WANDER + j, i] = wander
                state[Z_OUT + j, i] = truth[j, i] + wander + cfg[K_WHITE] * n_white
                state[Z_OUT + 3 + j, i] = truth[3 + j, i] + cfg[K_VELOCITY] * n_velocity
            state[Z_GPS_DOWN, i] = state[Z_OUT + 2, i]
            state[Z_GPS_N, i] = gps_n
        if cfg[K_SONAR] != 0.0:
            _sonar_or_gps_down(cfg, key, t, -truth[2, i], state, i)
        for k in range(12):
            out[k, i] = state[Z_OUT + k, i]


@njit(cache=True, inline="always", error_model="numpy")
def _sonar_or_gps_down(cfg, key, t: float, true_height: float, state, i: int) -> None:
    """The held down position of airship i from the sonar while it is in range, else from the
    GPS: after K_SONAR_OUTLIERS successive readings beyond its range the GPS takes over, and
    the sonar again at its next reading in range (sec 4.1.4.3)."""
    due, number = _due(t, cfg[K_SONAR_RATE], state[Z_SONAR_N, i])
    if due:
        reading = true_height + cfg[K_SONAR_NOISE] * _normals(key, _SONAR, number, 0)[0]
        if reading <= cfg[K_SONAR_RANGE]:
            state[Z_OUTLIERS, i] = 0.0
            state[Z_SONAR, i] = max(reading, 0.0)
        else:
            state[Z_OUTLIERS, i] += 1.0
            if state[Z_OUTLIERS, i] >= cfg[K_SONAR_OUTLIERS]:
                state[Z_SONAR, i] = math.nan
        state[Z_SONAR_N, i] = number
    sonar = state[Z_SONAR, i]
    state[Z_OUT + 2, i] = state[Z_GPS_DOWN, i] if math.isnan(sonar) else -sonar


class SensorState(NamedTuple):
    """What `sense_columns` reads of n airships' sensors: the configuration `config`
    (`sensor_config`; NO_SENSORS for ideal ones), runs first.. of seed `seed`, and their
    `state` (STATE_SIZE x n), kept from call to call."""

    config: np.ndarray
    seed: int
    first: int
    state: np.ndarray


class Sensors:
    """The sensors of n airships, runs first .. first + n - 1 of a seed: their true measurement
    vectors into the measured ones, tick by tick (`sense_columns`; deterministic for a seed)."""

    def __init__(self, model: str = "ideal", seed: int = 0, first: int = 0, n: int = 1) -> None:
        self.config = sensor_config(model)
        self.model, self.seed, self.first = model, seed, first
        self.state = sensor_state(n)
        self.satellites: int | None = GPS[model].satellites if model in GPS else None

    def record(self) -> SensorState:
        """The sensors as the compiled flight reads them (live arrays)."""
        return SensorState(self.config, self.seed, self.first, self.state)

    def measure(self, t: float, truth: np.ndarray) -> np.ndarray:
        """One airship's measurement at time t for its true state `truth` (same layout)."""
        return self.measure_columns(t, truth.reshape(12, 1))[:, 0]

    def measure_columns(self, t: float, truth: np.ndarray) -> np.ndarray:
        """The measurements at time t (12 x n) for the true states `truth` (12 x n, one airship
        per column)."""
        if self.model == "ideal":
            return truth.copy()
        out = np.empty((12, truth.shape[1]))
        sense_columns(self.config, self.seed, self.first, t, np.ascontiguousarray(truth), self.state, out)
        return out
