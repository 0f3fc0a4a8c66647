"""Per-thruster force demands of the five PID loops and their allocation to thrust and servo
angle (sec 3.2, eq 3.1-3.4, with the signs derived from the thruster geometry).

Sign derivation, thruster i at r_i = (r_x, r_y, 0) with up-thrust U_i and forward thrust F_i
(body force (F_i, 0, -U_i)): M_x = -sum r_y*U_i, M_y = +sum r_x*U_i, M_z = -sum r_y*F_i
(moment about z: r_x*F_y - r_y*F_x; eq 2.40 as printed drops the sign). A positive error
must give a corrective moment or force:
- roll error > 0 -> +M_x: less up-thrust on the right thrusters 1, 2, more on 3, 4;
- pitch error > 0 -> +M_y (nose up): more up-thrust on the front thrusters 1, 4;
- yaw (or yaw-rate) error > 0 -> +M_z: backward thrust on 1, 2, forward on 3, 4 (eq 3.1, 4.8);
- speed error > 0 -> forward thrust on all four; height error > 0 -> up-thrust on all four.
"""

from __future__ import annotations

import math

import numpy as np

from accel.kernels import lane_kernel
from accel.lanemath import atan2
from control.layout import L_HEIGHT, L_PITCH, L_ROLL, L_SPEED, L_YAW, L_YAW_RATE, N_LOOPS

# LOOP_SIGN[loop, i]: sign of the loop's output on thruster i+1; LOOP_AXIS[loop]: 0 forward, 1 up.
LOOP_SIGN = np.zeros((N_LOOPS, 4))
LOOP_SIGN[L_ROLL] = (-1.0, -1.0, 1.0, 1.0)
LOOP_SIGN[L_PITCH] = (1.0, -1.0, -1.0, 1.0)
LOOP_SIGN[L_YAW] = (-1.0, -1.0, 1.0, 1.0)
LOOP_SIGN[L_SPEED] = (1.0, 1.0, 1.0, 1.0)
LOOP_SIGN[L_HEIGHT] = (1.0, 1.0, 1.0, 1.0)
LOOP_SIGN[L_YAW_RATE] = LOOP_SIGN[L_YAW]
LOOP_AXIS = np.zeros(N_LOOPS, dtype=np.int64)
LOOP_AXIS[L_ROLL] = LOOP_AXIS[L_PITCH] = LOOP_AXIS[L_HEIGHT] = 1


@lane_kernel
def forward_demand(i: int, speed_out: float, yaw_out: float) -> float:
    """T_ix,u + T_ix,psi [N]: thruster i's forward (body x) demand, eq 3.1 plus its speed analogue.

    `yaw_out` is the output of the yaw loop or, when active, of the yaw-rate loop (eq 4.8).
    """
    return speed_out * LOOP_SIGN[L_SPEED, i] + yaw_out * LOOP_SIGN[L_YAW, i]


@lane_kernel
def up_demand(i: int, height_out: float, roll_out: float, pitch_out: float) -> float:
    """T_iz,h + T_iz,phi + T_iz,theta [N], counted positive UP: eq 3.2 plus its roll and pitch
    analogues (eq 3.2 and 3.4 mix 'up' and 'body z'; here z-demands are up-thrust)."""
    return (height_out * LOOP_SIGN[L_HEIGHT, i] + roll_out * LOOP_SIGN[L_ROLL, i]
            + pitch_out * LOOP_SIGN[L_PITCH, i])


@lane_kernel
def allocate(forward: float, up: float, thrust_max: float) -> tuple[float, float, float, float]:
    """Thrust T [N] and servo angle alpha [rad] for a demand (forward, up), eq 3.3-3.4 with the
    signs fixed: alpha = atan2(forward, up), T = hypot(forward, up); returns (T, alpha,
    delivered forward, delivered up).

    A thruster cannot push down: when up < 0 the servo goes to the limit on the side of the
    forward demand (+90 deg when forward >= 0, else -90 deg) and T = |forward|, so only the
    forward part is delivered. T is then limited to [0, thrust_max] keeping the direction.
    """
    if up >= 0.0:
        alpha = atan2(forward, up + 0.0)  # + 0.0 turns -0.0 into 0.0 (atan2 -> pi)
        thrust = math.sqrt(forward * forward + up * up)  # hypot, without its slow overflow guard
    else:
        alpha = math.pi / 2.0 if forward >= 0.0 else -math.pi / 2.0
        thrust = abs(forward)
        up = 0.0
    if thrust <= thrust_max:
        return thrust, alpha, forward, up
    scale = thrust_max / thrust
    return thrust_max, alpha, forward * scale, up * scale
