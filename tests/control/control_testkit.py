"""Helpers for the control tests: measurements, setpoints and the thruster wrench computed
independently of the controller (Table 4-3 positions, thruster force formula)."""

from __future__ import annotations

import math

import numpy as np

from control.gains import GainSet
from control.layout import (
    CMD_SIZE,
    M_DOWN,
    M_P,
    M_PITCH,
    M_Q,
    M_R,
    M_ROLL,
    M_VD,
    M_VE,
    M_VN,
    M_YAW,
    MEAS_SIZE,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    S_YAW_RATE,
    SETP_SIZE,
)
from control.llc import llc_initial_state, llc_step

# mk2-parameters.md, Table 4-3: thruster positions from the CB, body frame [m]
POSITIONS = np.array([[1.172, 0.994, 0.0], [-1.025, 0.977, 0.0],
                      [-1.025, -0.977, 0.0], [1.172, -0.994, 0.0]])
DT = 0.02


def meas(height=4.0, roll=0.0, pitch=0.0, yaw=0.0, vn=0.0, ve=0.0, vd=0.0, p=0.0, q=0.0, r=0.0,
         north=0.0, east=0.0) -> np.ndarray:
    """A measurement (angles in rad)."""
    m = np.zeros(MEAS_SIZE)
    m[0], m[1], m[M_DOWN] = north, east, -height
    m[M_VN], m[M_VE], m[M_VD] = vn, ve, vd
    m[M_ROLL], m[M_PITCH], m[M_YAW] = roll, pitch, yaw
    m[M_P], m[M_Q], m[M_R] = p, q, r
    return m


def setp(height=4.0, roll=0.0, pitch=0.0, yaw=0.0, u=0.0, yaw_rate=math.nan) -> np.ndarray:
    """LLC setpoints (angles in rad)."""
    s = np.zeros(SETP_SIZE)
    s[S_ROLL], s[S_PITCH], s[S_YAW], s[S_U], s[S_HEIGHT], s[S_YAW_RATE] = (
        roll, pitch, yaw, u, height, yaw_rate)
    return s


def wrench(cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total body force [N] and moment about the CB [N m] of a command: each thruster pushes
    T*[sin(alpha), 0, -cos(alpha)] at its Table 4-3 position."""
    force, moment = np.zeros(3), np.zeros(3)
    for i in range(4):
        f = cmd[i] * np.array([math.sin(cmd[4 + i]), 0.0, -math.cos(cmd[4 + i])])
        force += f
        moment += np.cross(POSITIONS[i], f)
    return force, moment


def llc_command(m: np.ndarray, s: np.ndarray, gains: GainSet | None = None, params=None,
                state=None) -> np.ndarray:
    """One LLC tick from a fresh state (or the given one)."""
    params = (gains or GainSet.preset()).to_params() if params is None else params
    state = llc_initial_state(params) if state is None else state
    cmd = np.zeros(CMD_SIZE)
    llc_step(params, state, m, s, DT, cmd)
    return cmd
