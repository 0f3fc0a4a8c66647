"""Frozen thrusts (sec 4.2.7, 4.2.8): hold each thruster at its average over the last seconds
of commands.

As in sec 4.2.8, each thruster's force is averaged as a vector (forward and up components)
and the held thrust and servo angle are that average's magnitude and tilt. With a servo
override (sec 4.2.7 held the servos at 0 deg) the held thrust is the average up-thrust.

Kernel signature: frozen_command(history f8[k, CMD_SIZE], servo_override f8[4] (rad, NaN =
no override), cmd_out f8[CMD_SIZE]) -> None, over the k commands of the averaging window.
"""

from __future__ import annotations

import math

import numpy as np

from accel.kernels import kernel
from control.allocation import allocate
from control.layout import C_SERVO, C_THRUST, CMD_SIZE, N_THRUSTERS

FROZEN_AVERAGE_S = 5.0  # the averaging window of a frozen mode commanded without one (a MAVLink mode carries none)


@kernel
def frozen_command(history: np.ndarray, servo_override: np.ndarray, cmd_out: np.ndarray) -> None:
    """The frozen command from the commands of the window (k >= 1 rows)."""
    k = history.shape[0]
    for i in range(N_THRUSTERS):
        fwd = 0.0
        up = 0.0
        for j in range(k):
            thrust, alpha = history[j, C_THRUST + i], history[j, C_SERVO + i]
            fwd += thrust * math.sin(alpha)
            up += thrust * math.cos(alpha)
        fwd /= k
        up /= k
        if math.isnan(servo_override[i]):
            cmd_out[C_THRUST + i], cmd_out[C_SERVO + i], _, _ = allocate(fwd, up, math.inf)
        else:
            cmd_out[C_THRUST + i] = max(up, 0.0)
            cmd_out[C_SERVO + i] = servo_override[i]


class CommandHistory:
    """Ring buffer of the commands of the last `span_s` seconds, with their times: `times`,
    `cmds` and the next slot `next` (a one-element array, so that compiled code that pushes
    commands into the same arrays moves it too)."""

    def __init__(self, span_s: float, dt_s: float):
        self.span_s = span_s
        self.times = np.full(int(math.ceil(span_s / dt_s)) + 2, -math.inf)
        self.cmds = np.zeros((self.times.size, CMD_SIZE))
        self.next = np.zeros(1, dtype=np.int64)

    def push(self, t: float, cmd: np.ndarray) -> None:
        slot = int(self.next[0])
        self.times[slot] = t
        self.cmds[slot] = cmd
        self.next[0] = (slot + 1) % self.times.size

    def window(self, t_now: float, average_s: float) -> np.ndarray:
        """The commands of the window (t_now - average_s, t_now]: (k, CMD_SIZE), k may be 0."""
        if not 0.0 < average_s <= self.span_s:
            raise ValueError(f"average_s: {average_s:g} is out of range (0, {self.span_s:g}] s")
        keep = self.times > t_now - average_s + 1e-9  # the boundary sample is out
        return self.cmds[keep]
