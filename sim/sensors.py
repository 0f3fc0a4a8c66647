"""What the flight software sees: the sensor models of sec 4.1.4.

`ideal` passes the true state through. `dgps` is the Stinger Dome set-up: IMU at 20 Hz and
differential GPS (centimetre-level, 10 solutions/s) for position, velocity and height. `sgps`
is the outdoor set-up: IMU at 20 Hz, single GPS (metre-level, a slowly wandering error) at 5 Hz
and the sonar for height below about 6 m; after 5 successive sonar readings beyond 6 m the
height switches to GPS, and back to the sonar at the next reading in range (sec 4.1.4.3).
Each output is held between its sensor's updates. The measurement vector is the controller's
input layout: north, east, down, vn, ve, vd, roll, pitch, yaw, p, q, r (SI, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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


class Sensors:
    """Turns the true 12-vector into the measured one, tick by tick (deterministic for a seed)."""

    def __init__(self, model: str = "ideal", seed: int = 0) -> None:
        if model not in SENSOR_MODELS:
            raise ValueError(f"sensors: unknown model {model!r} (known: {', '.join(SENSOR_MODELS)})")
        self.model = model
        self.rng = np.random.default_rng(seed + 7919)
        self.out = np.zeros(12)
        self.next_imu = self.next_gps = self.next_sonar = 0.0
        self.wander = np.zeros(3)
        self.gps_down = 0.0
        self.sonar_height: float | None = None
        self.outliers = 0
        self.satellites: int | None = GPS[model].satellites if model in GPS else None

    def measure(self, t: float, truth: np.ndarray) -> np.ndarray:
        """The measurement at time t for the true state `truth` (same layout)."""
        if self.model == "ideal":
            return truth.copy()
        if t >= self.next_imu:
            self.next_imu += 1.0 / IMU_RATE_HZ
            noise = self.rng.standard_normal(6)
            self.out[6:9] = truth[6:9] + noise[:3] * (IMU_ATTITUDE_RAD, IMU_ATTITUDE_RAD, IMU_YAW_RAD)
            self.out[9:12] = truth[9:12] + noise[3:] * IMU_RATE_RAD_S
        spec = GPS[self.model]
        if t >= self.next_gps:
            self.next_gps += 1.0 / spec.rate_hz
            decay = math.exp(-1.0 / (spec.rate_hz * spec.wander_tau_s))
            drive = spec.wander_m * math.sqrt(1.0 - decay * decay) * np.array([1.0, 1.0, 1.5])
            self.wander = decay * self.wander + drive * self.rng.standard_normal(3)
            self.out[0:3] = truth[0:3] + self.wander + spec.white_m * self.rng.standard_normal(3)
            self.out[3:6] = truth[3:6] + spec.velocity_mps * self.rng.standard_normal(3)
            self.gps_down = self.out[2]
        if self.model == "sgps":
            self.out[2] = self._sonar_or_gps_down(t, -truth[2])
        return self.out.copy()

    def _sonar_or_gps_down(self, t: float, true_height: float) -> float:
        """Down position from the sonar while it is in range, else from the GPS (sec 4.1.4.3)."""
        if t >= self.next_sonar:
            self.next_sonar += 1.0 / SONAR_RATE_HZ
            reading = true_height + SONAR_NOISE_M * self.rng.standard_normal()
            if reading <= SONAR_RANGE_M:
                self.outliers = 0
                self.sonar_height = max(reading, 0.0)
            else:
                self.outliers += 1
                if self.outliers >= SONAR_OUTLIERS:
                    self.sonar_height = None
        if self.sonar_height is None:
            return self.gps_down
        return -self.sonar_height
