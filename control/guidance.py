"""The high-level controller (sec 3.3): the dynamics-based guidance (sec 3.3.2, the default) and
the ghost-vehicle guidance (sec 3.3.1) as one numba kernel, plus its configuration.

Kernel signature (array layouts and units in control.layout):
    guidance_step(cfg f8[GCFG_SIZE], gstate f8[GSTATE_SIZE], waypoints f8[n, 3] (N, E, D in m),
                  meas f8[MEAS_SIZE], dt float [s], setp_out f8[SETP_SIZE]) -> None
For many airships at once, `guidance_step_columns` takes gstate, meas and setp_out with one
airship per column: the dynamics-based law and the hover then run on SIMD lanes (the waypoint
switches and the ghost law airship by airship).

The first wayline runs from waypoint 0 to waypoint 1; the target moves to the next waypoint
when the airship is within the switch radius of it (3-D distance), or once its along-track
position passes the target (so a miss wider than the radius does not send it along the
line's extension forever). After the last waypoint it hovers there: roll and pitch setpoints
level (pitch rate-limited to 0), h_d driven to the last waypoint's height by the height law;
within the switch radius u_d = 0 and the heading is held; blown outside it (the LLC has no sway
control), it turns back toward the waypoint at the yaw-rate limit and flies to it at K_P_h per
metre beyond the radius, at most u_d (see `_hover`). On the first tick the setpoints start
from the measured yaw, pitch (limited) and height. psi_d is integrated, so it is continuous and may leave
+-180 deg; the LLC wraps the yaw error.

On the waylines the forward-speed setpoint is u_d as printed (sec 3.3.2.4), unless the setting
`turn_anticipation` (0 to 1) cuts it at the turns, the thesis' own next step (Ch. 5: guidance
that also generates the desired velocity, "regulating the velocity to reduce cross-track errors
at the turns"): see `_speed` and `control.guidance_laws.speed_cut`.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from accel.kernels import column, kernel, lane_kernel
from accel.lanemath import atan2, sincos
from control.geofence import FENCE_COLS, checked_fence, fence_breached
from control.guidance_laws import (
    SPEED_CUT_RATE,
    course_angles,
    ghost_setpoints,
    height_setpoint_rate,
    pitch_setpoint_rate,
    rate_limited,
    speed_cut,
    to_track_frame,
    track_rotation,
    wayline_angles,
    yaw_setpoint_rate,
)
from control.kinematics import wrap_angle
from control.layout import (
    G_A,
    G_B,
    G_CHI_MAX,
    G_ETA_MAX,
    G_FENCE,
    G_KP_CHI,
    G_KP_ETA,
    G_KP_H,
    G_LAW,
    G_LOOKAHEAD,
    G_MIN_GROUND_SPEED,
    G_PHI_D,
    G_PSI_RATE_MAX,
    G_SWITCH_RADIUS,
    G_THETA_MAX,
    G_THETA_RATE_MAX,
    G_TURN_ANTICIPATION,
    G_U_D,
    GCFG_SIZE,
    GS_BREACH,
    GS_BREACH_AT,
    GS_CHI_T,
    GS_DIR,
    GS_DONE,
    GS_ETA_T,
    GS_FRESH,
    GS_FROM,
    GS_H_D,
    GS_HOLD_LEFT,
    GS_HOVER,
    GS_HOVER_AT,
    GS_LEG_U,
    GS_LENGTH,
    GS_LINE,
    GS_PSI_D,
    GS_ROT,
    GS_SAFE,
    GS_SPEED_CUT,
    GS_TARGET,
    GS_THETA_D,
    GS_U_D,
    GS_W0,
    GS_XT,
    GS_YT,
    GS_ZT,
    GSTATE_SIZE,
    LAW_DYNAMIC,
    LAW_GHOST,
    M_DOWN,
    M_EAST,
    M_NORTH,
    M_PITCH,
    M_VD,
    M_VE,
    M_VN,
    M_YAW,
    ROUTE_COLS,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    S_YAW_RATE,
    W_HOLD,
    W_NEXT,
    W_SPEED,
)

MAX_HOLD_S = 86_400.0  # a hold at a waypoint, at most [s]
U_D_MAX_MPS = 5.0  # the forward-speed setting, and a leg's, at most


class GuidanceConfig(BaseModel):
    """Guidance settings in the thesis' units; defaults are Table 4-9 and sec 3.3.1."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    law: Literal["dynamic", "ghost"] = "dynamic"
    kp_chi: float = Field(0.1, ge=0.0, le=5.0, description="K_P_chi [1/s]")
    kp_eta: float = Field(0.1, ge=0.0, le=5.0, description="K_P_eta [1/s]")
    kp_h: float = Field(0.2, ge=0.0, le=5.0, description="K_P_h [1/s]")
    chi_max_deg: float = Field(45.0, gt=0.0, le=90.0, description="chi~_max [deg]")
    a_per_m: float = Field(1.2, gt=0.0, le=20.0, description="a [1/m]")
    eta_max_deg: float = Field(20.0, gt=0.0, le=45.0, description="eta^_max [deg]")
    b_per_m: float = Field(0.8, gt=0.0, le=20.0, description="b [1/m]")
    psi_rate_max_dps: float = Field(15.0, gt=0.0, le=180.0, description="psi_d rate limit")
    theta_rate_max_dps: float = Field(5.0, gt=0.0, le=180.0, description="theta_d rate limit")
    theta_max_deg: float = Field(20.0, gt=0.0, le=45.0, description="|theta_d| limit [deg]")
    u_d_mps: float = Field(1.0, ge=0.0, le=U_D_MAX_MPS, description="desired forward speed [m/s]")
    phi_d_deg: float = Field(0.0, ge=-30.0, le=30.0, description="desired roll [deg]")
    switch_radius_m: float = Field(4.0, gt=0.0, le=100.0, description="wayline switch radius")
    lookahead_m: float = Field(4.0, gt=0.0, le=100.0, description="ghost look-ahead Delta [m]")
    min_ground_speed_mps: float = Field(0.1, gt=0.0, le=2.0,
                                        description="below it the course angles fall back to yaw/pitch")
    turn_anticipation: float = Field(0.0, ge=0.0, le=1.0,
                                     description="0: u_d as printed; 1: u_d cut at the turns (see _speed)")

    def updated(self, update: dict) -> GuidanceConfig:
        """A validated copy with `update` applied (pydantic.ValidationError, a ValueError,
        names the field); no coercion: "3" and true are not numbers."""
        return GuidanceConfig.model_validate({**self.model_dump(), **update}, strict=True)

    def to_array(self) -> np.ndarray:
        """The SI config array of `guidance_step` (layout G_*)."""
        cfg = np.zeros(GCFG_SIZE)
        rad = math.radians
        cfg[G_LAW] = LAW_GHOST if self.law == "ghost" else LAW_DYNAMIC
        cfg[G_KP_CHI], cfg[G_KP_ETA], cfg[G_KP_H] = self.kp_chi, self.kp_eta, self.kp_h
        cfg[G_CHI_MAX], cfg[G_A] = rad(self.chi_max_deg), self.a_per_m
        cfg[G_ETA_MAX], cfg[G_B] = rad(self.eta_max_deg), self.b_per_m
        cfg[G_PSI_RATE_MAX] = rad(self.psi_rate_max_dps)
        cfg[G_THETA_RATE_MAX] = rad(self.theta_rate_max_dps)
        cfg[G_THETA_MAX] = rad(self.theta_max_deg)
        cfg[G_U_D], cfg[G_PHI_D] = self.u_d_mps, rad(self.phi_d_deg)
        cfg[G_SWITCH_RADIUS], cfg[G_LOOKAHEAD] = self.switch_radius_m, self.lookahead_m
        cfg[G_MIN_GROUND_SPEED] = self.min_ground_speed_mps
        cfg[G_TURN_ANTICIPATION] = self.turn_anticipation
        return cfg


def _per_waypoint(field: str, values, n: int, lo: float, hi: float, default: float,
                  above: bool) -> np.ndarray:
    """One number per waypoint (None: `default`) within lo..hi (lo excluded when `above`)."""
    out = np.full(n, default)
    if values is None:
        return out
    values = list(values)
    if len(values) != n:
        raise ValueError(f"{field}: need one value per waypoint ({n}), got {len(values)}")
    for i, v in enumerate(values):
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
            raise ValueError(f"{field}[{i}]: must be a finite number or null, got {v!r}")
        if not (lo < v if above else lo <= v) or v > hi:
            raise ValueError(f"{field}[{i}]: {v:g} is out of range {'(' if above else '['}{lo:g}, {hi:g}]")
        out[i] = float(v)
    return out


def checked_waypoints(waypoints, leg_speeds_mps=None, holds_s=None, loop_to: int | None = None) -> np.ndarray:
    """The route the kernel flies (control.layout W_*: C-contiguous float64 (n, ROUTE_COLS)) of
    waypoints [[N, E, D] m, ...] and their timeline: `leg_speeds_mps`, one per waypoint, the u_d
    of the wayline leaving it (None: the setting's u_d); `holds_s`, seconds to hover at each once
    reached (the first waypoint's only when a loop comes back to it); `loop_to`: after the last
    waypoint fly on to this one, for ever. A route (n, ROUTE_COLS) is checked the same way.
    ValueError naming the field when not valid."""
    arr = np.ascontiguousarray(waypoints, dtype=np.float64)
    if arr.ndim == 2 and arr.shape[1] == ROUTE_COLS and leg_speeds_mps is None and holds_s is None \
            and loop_to is None:
        return _checked_route(arr)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 2:
        raise ValueError(f"waypoints: need a list of at least 2 [N, E, D] points, "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("waypoints: every coordinate must be a finite number")
    n = arr.shape[0]
    route = np.empty((n, ROUTE_COLS))
    route[:, :3] = arr
    route[:, W_SPEED] = _per_waypoint("leg_speeds_mps", leg_speeds_mps, n, 0.0,
                                      U_D_MAX_MPS, math.nan, True)
    route[:, W_HOLD] = _per_waypoint("holds_s", holds_s, n, 0.0, MAX_HOLD_S, 0.0, False)
    route[:, W_NEXT] = np.arange(1, n + 1)
    route[n - 1, W_NEXT] = -1.0
    if loop_to is not None:
        if isinstance(loop_to, bool) or not isinstance(loop_to, (int, np.integer)) or not 0 <= loop_to <= n - 2:
            raise ValueError(f"loop_to: must be a waypoint index from 0 to {n - 2} (before the last), got {loop_to!r}")
        route[n - 1, W_NEXT] = float(loop_to)
    return route


def _checked_route(route: np.ndarray) -> np.ndarray:
    n = route.shape[0]
    following = route[:-1, W_NEXT]
    if n < 2 or not np.array_equal(following, np.arange(1, n)):
        raise ValueError("waypoints: a route's W_NEXT must be the next waypoint but for the last")
    last = int(route[-1, W_NEXT])
    speeds = [None if math.isnan(v) else float(v) for v in route[:, W_SPEED]]
    return checked_waypoints(route[:, :3], speeds, route[:, W_HOLD].tolist(), None if last < 0 else last)


def guidance_array(config: GuidanceConfig, fence: np.ndarray | None = None) -> np.ndarray:
    """The kernel's config array: the settings (`GuidanceConfig.to_array`) followed by the
    geofence's rows (control.geofence; None or empty: no fence)."""
    return np.concatenate([config.to_array(), checked_fence(fence).ravel()])


@lane_kernel
def config_fence(cfg: np.ndarray) -> np.ndarray:
    """The fence rows of a config array (a view; no rows: no fence). Inlined, as `column`: a
    kernel without reference counting may return only an array it was given."""
    return cfg[G_FENCE:].reshape(((cfg.shape[0] - G_FENCE) // FENCE_COLS, FENCE_COLS))


@kernel
def guidance_reset(gstate: np.ndarray) -> None:
    """Reset `gstate` in place: the next tick starts at wayline 0 -> 1 from the measured state.
    Call it whenever the waypoints change (the wayline geometry is cached by index)."""
    gstate[:] = math.nan
    gstate[GS_LINE] = -1.0
    gstate[GS_FRESH] = 1.0
    gstate[GS_TARGET] = 1.0
    gstate[GS_DONE] = 0.0
    gstate[GS_SPEED_CUT] = 0.0
    gstate[GS_HOVER] = 0.0
    gstate[GS_FROM] = 0.0
    gstate[GS_BREACH] = 0.0


def guidance_initial_state() -> np.ndarray:
    """A fresh guidance state (see guidance_reset)."""
    gstate = np.empty(GSTATE_SIZE)
    guidance_reset(gstate)
    return gstate


@kernel
def _wayline(gstates: np.ndarray, i: int, waypoints: np.ndarray, target: int) -> None:
    """Cache the geometry of the wayline ending at `target` (Fig 3-14, eq 3.10) in gstate: from
    GS_FROM when the route goes from it to `target` (a loop back, the end of a hold), else from
    the waypoint before."""
    n = waypoints.shape[0]
    start = int(gstates[GS_FROM, i])
    if start < 0 or start >= n or int(waypoints[start, W_NEXT]) != target:
        start = target - 1 if target > 0 else n - 1
    dn = waypoints[target, 0] - waypoints[start, 0]
    de = waypoints[target, 1] - waypoints[start, 1]
    dd = waypoints[target, 2] - waypoints[start, 2]
    chi_t, eta_t, length = wayline_angles(dn, de, dd)
    gstates[GS_CHI_T, i], gstates[GS_ETA_T, i], gstates[GS_LENGTH, i] = chi_t, eta_t, length
    cc, sc, ce, se = track_rotation(chi_t, eta_t)
    gstates[GS_ROT, i], gstates[GS_ROT + 1, i] = cc, sc
    gstates[GS_ROT + 2, i], gstates[GS_ROT + 3, i] = ce, se
    scale = 1.0 / length if length > 0.0 else 0.0
    for k in range(3):
        gstates[GS_W0 + k, i] = waypoints[start, k]
    gstates[GS_DIR, i], gstates[GS_DIR + 1, i], gstates[GS_DIR + 2, i] = dn * scale, de * scale, dd * scale
    gstates[GS_FROM, i] = start
    gstates[GS_LEG_U, i] = waypoints[start, W_SPEED]
    gstates[GS_LINE, i] = target


@lane_kernel
def track_position(gstates: np.ndarray, i: int, meas: np.ndarray) -> tuple[float, float, float]:
    """The airship in the active wayline's track frame, r_t = R (r_a - W_prev) (eq 3.11 fixed)."""
    return to_track_frame(gstates[GS_ROT, i], gstates[GS_ROT + 1, i], gstates[GS_ROT + 2, i],
                          gstates[GS_ROT + 3, i], meas[M_NORTH, i] - gstates[GS_W0, i],
                          meas[M_EAST, i] - gstates[GS_W0 + 1, i], meas[M_DOWN, i] - gstates[GS_W0 + 2, i])


@lane_kernel
def _wayline_done(cfg: np.ndarray, gstates: np.ndarray, i: int, x_t: float, y_t: float,
                  z_t: float) -> bool:
    """True when the cached wayline is done for an airship at (x_t, y_t, z_t) in its track
    frame: within the switch radius of its target (at (length, 0, 0)), past it along the
    track, or of zero length."""
    length, radius = gstates[GS_LENGTH, i], cfg[G_SWITCH_RADIUS]
    dx = x_t - length
    return length <= 1e-9 or dx * dx + y_t * y_t + z_t * z_t <= radius * radius or x_t >= length


@kernel
def _switch_due(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray) -> bool:
    """`_wayline_done` at the measured position."""
    x_t, y_t, z_t = track_position(gstates, i, meas)
    return _wayline_done(cfg, gstates, i, x_t, y_t, z_t)


@kernel
def _hover_at(gstates: np.ndarray, i: int, north: float, east: float, down: float) -> None:
    """Hover from now on at (north, east, down) [m] (see `_hover`)."""
    gstates[GS_HOVER, i] = 1.0
    gstates[GS_HOVER_AT, i], gstates[GS_HOVER_AT + 1, i], gstates[GS_HOVER_AT + 2, i] = north, east, down


@kernel
def _reached(gstates: np.ndarray, i: int, waypoints: np.ndarray, target: int) -> bool:
    """The target waypoint is reached: True when the airship hovers there now, for its hold
    (GS_HOLD_LEFT) or, at the end of the route, for good (GS_DONE)."""
    gstates[GS_TARGET, i] = target
    hold, last = waypoints[target, W_HOLD] > 0.0, waypoints[target, W_NEXT] < 0.0
    if hold:
        gstates[GS_HOLD_LEFT, i] = waypoints[target, W_HOLD]
    elif last:
        gstates[GS_DONE, i] = 1.0
    if hold or last:
        _hover_at(gstates, i, waypoints[target, 0], waypoints[target, 1], waypoints[target, 2])
    return hold or last


@kernel
def _advance(cfg: np.ndarray, gstates: np.ndarray, i: int, waypoints: np.ndarray,
             meas: np.ndarray) -> None:
    """Move the target past reached (or passed, or zero-length) waylines, along the route's
    W_NEXT, at most once round it per tick; stop at a waypoint with a hold, and at the end
    (GS_DONE)."""
    n = waypoints.shape[0]
    target = int(gstates[GS_TARGET, i])
    if target >= n:
        _reached(gstates, i, waypoints, n - 1)
        return
    if gstates[GS_LINE, i] != target:
        _wayline(gstates, i, waypoints, target)
    for _ in range(n):
        if not _switch_due(cfg, gstates, i, meas):
            break
        if _reached(gstates, i, waypoints, target):
            return
        gstates[GS_FROM, i] = target
        target = int(waypoints[target, W_NEXT])
        _wayline(gstates, i, waypoints, target)
    gstates[GS_TARGET, i] = target


@kernel
def _hold_tick(gstates: np.ndarray, i: int, waypoints: np.ndarray, dt: float) -> None:
    """Count a hold down; at its end fly on to the next waypoint (or, at the end of the route,
    stay: GS_DONE)."""
    left = gstates[GS_HOLD_LEFT, i] - dt
    gstates[GS_HOLD_LEFT, i] = left
    if left > 1e-9:
        return
    gstates[GS_HOLD_LEFT, i] = math.nan
    target = int(gstates[GS_TARGET, i])
    after = int(waypoints[target, W_NEXT])
    if after < 0:
        gstates[GS_DONE, i] = 1.0
        return
    gstates[GS_HOVER, i] = 0.0
    gstates[GS_FROM, i] = target
    gstates[GS_TARGET, i] = after


@kernel
def _capture(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray) -> None:
    """On the first tick the setpoints start from the measured yaw, pitch (limited) and height."""
    if gstates[GS_FRESH, i] != 0.0:
        gstates[GS_PSI_D, i] = meas[M_YAW, i]
        gstates[GS_THETA_D, i] = min(max(meas[M_PITCH, i], -cfg[G_THETA_MAX]), cfg[G_THETA_MAX])
        gstates[GS_H_D, i] = -meas[M_DOWN, i]
        gstates[GS_FRESH, i] = 0.0


@kernel
def _fence_check(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray) -> None:
    """The guidance' geofence failsafe: on a breach (control.geofence.fence_breached: outside
    now or within the look-ahead) hover at the last position measured inside (GS_SAFE; the
    position now if none) for good (GS_BREACH, counting the steps since; the measurement in
    GS_BREACH_AT); else remember the position as inside."""
    if gstates[GS_BREACH, i] != 0.0:
        gstates[GS_BREACH, i] += 1.0  # steps since the breach: a batch runner finds its tick
        return
    north, east, down = meas[M_NORTH, i], meas[M_EAST, i], meas[M_DOWN, i]
    vn, ve = meas[M_VN, i], meas[M_VE, i]
    if not fence_breached(config_fence(cfg), north, east, vn, ve):
        gstates[GS_SAFE, i], gstates[GS_SAFE + 1, i], gstates[GS_SAFE + 2, i] = north, east, down
        return
    if math.isnan(gstates[GS_SAFE, i]):
        gstates[GS_SAFE, i], gstates[GS_SAFE + 1, i], gstates[GS_SAFE + 2, i] = north, east, down
    _capture(cfg, gstates, i, meas)
    gstates[GS_BREACH, i] = 1.0
    at = GS_BREACH_AT
    gstates[at, i], gstates[at + 1, i], gstates[at + 2, i], gstates[at + 3, i] = north, east, vn, ve
    gstates[GS_HOLD_LEFT, i] = math.nan
    _hover_at(gstates, i, gstates[GS_SAFE, i], gstates[GS_SAFE + 1, i], gstates[GS_SAFE + 2, i])


@lane_kernel
def _hover(cfg: np.ndarray, gstates: np.ndarray, i: int, waypoints: np.ndarray, meas: np.ndarray,
           dt: float) -> None:
    """Hover at GS_HOVER_AT (after the last waypoint, in a hold, after a geofence breach): pitch
    to level, h_d to its height, and within the switch radius the heading held at zero speed;
    outside it (blown off by the wind), turn back toward the point at the yaw-rate limit and fly
    back at K_P_h per metre beyond the radius, at most u_d, while heading toward it.
    Branch-free, for SIMD lanes: an airship still on its waylines is left as it is."""
    done = gstates[GS_HOVER, i] != 0.0
    theta_d, psi_d, h_d = gstates[GS_THETA_D, i], gstates[GS_PSI_D, i], gstates[GS_H_D, i]
    dn, de = gstates[GS_HOVER_AT, i] - meas[M_NORTH, i], gstates[GS_HOVER_AT + 1, i] - meas[M_EAST, i]
    beyond = math.sqrt(dn * dn + de * de) - cfg[G_SWITCH_RADIUS]
    error = wrap_angle(atan2(de, dn) - psi_d)
    back = done & (beyond > 0.0)
    u_back = min(cfg[G_U_D], cfg[G_KP_H] * beyond) * max(sincos(error)[1], 0.0)
    level = rate_limited(theta_d, -theta_d / dt, cfg[G_THETA_RATE_MAX], dt)
    gstates[GS_THETA_D, i] = level if done else theta_d
    h_rate = height_setpoint_rate(-gstates[GS_HOVER_AT + 2, i], 0.0, h_d, cfg[G_KP_H])
    gstates[GS_H_D, i] = h_d + h_rate * dt if done else h_d
    gstates[GS_PSI_D, i] = rate_limited(psi_d, error / dt, cfg[G_PSI_RATE_MAX], dt) if back else psi_d
    gstates[GS_U_D, i] = u_back if back else (0.0 if done else gstates[GS_U_D, i])
    for k in (GS_XT, GS_YT, GS_ZT):
        gstates[k, i] = math.nan if done else gstates[k, i]


@kernel
def _ghost(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray, dt: float) -> None:
    """Sec 3.3.1: chase a target point `lookahead` ahead of the closest point on the wayline
    (held at the target waypoint), with the dynamic law's rate limits and pitch limit."""
    length = gstates[GS_LENGTH, i]
    along = min(min(max(gstates[GS_XT, i], 0.0), length) + cfg[G_LOOKAHEAD], length)
    psi_t, theta_t, h_t = ghost_setpoints(
        gstates[GS_W0, i] + along * gstates[GS_DIR, i], gstates[GS_W0 + 1, i] + along * gstates[GS_DIR + 1, i],
        gstates[GS_W0 + 2, i] + along * gstates[GS_DIR + 2, i], meas[M_NORTH, i], meas[M_EAST, i],
        meas[M_DOWN, i], gstates[GS_PSI_D, i])
    psi_d = gstates[GS_PSI_D, i]
    gstates[GS_PSI_D, i] = rate_limited(psi_d, wrap_angle(psi_t - psi_d) / dt, cfg[G_PSI_RATE_MAX], dt)
    theta_d = rate_limited(gstates[GS_THETA_D, i], (theta_t - gstates[GS_THETA_D, i]) / dt,
                           cfg[G_THETA_RATE_MAX], dt)
    gstates[GS_THETA_D, i] = min(max(theta_d, -cfg[G_THETA_MAX]), cfg[G_THETA_MAX])
    gstates[GS_H_D, i] = h_t


@lane_kernel
def _dynamic(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray, dt: float) -> None:
    """Sec 3.3.2: integrate the psi_d, theta_d and h_d rates of eq 3.20, 3.23 and 3.26 into the
    setpoints (eq 3.21, 3.24, 3.27), with the course angles relative to the wayline as eq 3.12
    defines them (chi~ = chi - chi_t, eta^ = eta - eta_t); on the wayline; after the last waypoint
    they are left to `_hover`."""
    vn, ve, vd = meas[M_VN, i], meas[M_VE, i], meas[M_VD, i]
    eta_t, length = gstates[GS_ETA_T, i], gstates[GS_LENGTH, i]
    chi, eta = course_angles(vn, ve, vd, meas[M_YAW, i], meas[M_PITCH, i], cfg[G_MIN_GROUND_SPEED])
    chi_tilde, eta_hat = wrap_angle(chi - gstates[GS_CHI_T, i]), wrap_angle(eta - eta_t)
    dx_dt, dy_dt, dz_dt = to_track_frame(gstates[GS_ROT, i], gstates[GS_ROT + 1, i],
                                         gstates[GS_ROT + 2, i], gstates[GS_ROT + 3, i], vn, ve, vd)
    x_t, y_t, z_t = gstates[GS_XT, i], gstates[GS_YT, i], gstates[GS_ZT, i]
    psi_rate = yaw_setpoint_rate(y_t, dy_dt, chi_tilde, cfg[G_KP_CHI], cfg[G_CHI_MAX], cfg[G_A])
    psi_d = rate_limited(gstates[GS_PSI_D, i], psi_rate, cfg[G_PSI_RATE_MAX], dt)
    theta_rate = pitch_setpoint_rate(z_t, dz_dt, eta_hat, cfg[G_KP_ETA], cfg[G_ETA_MAX], cfg[G_B])
    theta_d = rate_limited(gstates[GS_THETA_D, i], theta_rate, cfg[G_THETA_RATE_MAX], dt)
    on_segment = (0.0 < x_t) & (x_t < length)
    sin_eta_t = gstates[GS_ROT + 3, i]
    h_line = -gstates[GS_W0 + 2, i] + min(max(x_t, 0.0), length) * sin_eta_t
    h_line_rate = sin_eta_t * dx_dt if on_segment else 0.0
    h_d = gstates[GS_H_D, i]
    h_d += height_setpoint_rate(h_line, h_line_rate, h_d, cfg[G_KP_H]) * dt
    flying = gstates[GS_HOVER, i] == 0.0
    gstates[GS_PSI_D, i] = psi_d if flying else gstates[GS_PSI_D, i]
    gstates[GS_THETA_D, i] = (min(max(theta_d, -cfg[G_THETA_MAX]), cfg[G_THETA_MAX]) if flying
                              else gstates[GS_THETA_D, i])
    gstates[GS_H_D, i] = h_d if flying else gstates[GS_H_D, i]


@kernel
def _begin(cfg: np.ndarray, gstates: np.ndarray, i: int, waypoints: np.ndarray, meas: np.ndarray,
           dt: float) -> None:
    """A tick's airship-by-airship work: setpoints from the measured state on the first tick,
    the waypoint switches, then (unless it hovers now: `_hover`) the track position and the
    ghost law."""
    _capture(cfg, gstates, i, meas)
    _advance(cfg, gstates, i, waypoints, meas)
    if gstates[GS_HOVER, i] == 0.0:
        gstates[GS_XT, i], gstates[GS_YT, i], gstates[GS_ZT, i] = track_position(gstates, i, meas)
        if cfg[G_LAW] == LAW_GHOST:
            _ghost(cfg, gstates, i, meas, dt)


@lane_kernel
def _speed(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray, dt: float) -> float:
    """The forward-speed setpoint on the waylines: u_d*(1 - turn_anticipation*cut), the cut
    (`control.guidance_laws.speed_cut`) of the ground course's angle chi~ to the active wayline
    (none below the minimum ground speed), kept in GS_SPEED_CUT: it grows by at most
    SPEED_CUT_RATE per second and falls at once. Both laws fly it; turn_anticipation 0 leaves
    u_d exactly as it is (the cut is always finite). u_d is the wayline's own (GS_LEG_U) when
    the route gives one, else the setting."""
    vn, ve = meas[M_VN, i], meas[M_VE, i]
    ground = math.sqrt(vn * vn + ve * ve)
    along = gstates[GS_ROT, i] * vn + gstates[GS_ROT + 1, i] * ve
    cos_error = along / ground if ground >= cfg[G_MIN_GROUND_SPEED] else 1.0
    cut = gstates[GS_SPEED_CUT, i]
    cut = min(speed_cut(cos_error), cut + SPEED_CUT_RATE * dt)
    gstates[GS_SPEED_CUT, i] = cut
    leg = gstates[GS_LEG_U, i]
    u_d = cfg[G_U_D] if math.isnan(leg) else leg
    return u_d * (1.0 - cfg[G_TURN_ANTICIPATION] * cut)


@lane_kernel
def _setpoints(cfg: np.ndarray, gstates: np.ndarray, i: int, meas: np.ndarray, dt: float,
               setps: np.ndarray) -> None:
    """The LLC setpoints of the guidance state (and turn anticipation's speed cut, `_speed`)."""
    u_wayline = _speed(cfg, gstates, i, meas, dt)
    setps[S_ROLL, i] = cfg[G_PHI_D]
    setps[S_PITCH, i] = gstates[GS_THETA_D, i]
    setps[S_YAW, i] = gstates[GS_PSI_D, i]
    setps[S_U, i] = gstates[GS_U_D, i] if gstates[GS_HOVER, i] != 0.0 else u_wayline
    setps[S_HEIGHT, i] = gstates[GS_H_D, i]
    setps[S_YAW_RATE, i] = math.nan


@lane_kernel
def _routine(cfg: np.ndarray, gstates: np.ndarray, i: int) -> bool:
    """True, for an airship not yet done, for a tick that only flies on along the cached wayline
    (its track position already in GS_XT..GS_ZT): not the first tick, and no switch due."""
    return (gstates[GS_FRESH, i] == 0.0 and gstates[GS_LINE, i] == gstates[GS_TARGET, i]
            and not _wayline_done(cfg, gstates, i, gstates[GS_XT, i], gstates[GS_YT, i], gstates[GS_ZT, i]))


@kernel
def guidance_step_columns(cfg: np.ndarray, gstates: np.ndarray, waypoints: np.ndarray,
                          meas: np.ndarray, dt: float, setps: np.ndarray) -> None:
    """One guidance tick of every airship, one per column of `gstates`, `meas` and `setps` (the
    setpoints out), on the route `waypoints` (control.layout W_*): each step for all airships
    in turn. The track positions, the dynamic law and the hover run on SIMD lanes; the fence
    check, the holds, the first tick, the switches and the ghost law airship by airship."""
    n = gstates.shape[1]
    for i in range(n):
        gstates[GS_XT, i], gstates[GS_YT, i], gstates[GS_ZT, i] = track_position(gstates, i, meas)
    ghost, hovering, fenced = cfg[G_LAW] == LAW_GHOST, False, cfg.shape[0] > G_FENCE
    for i in range(n):
        if fenced:
            _fence_check(cfg, gstates, i, meas)
        if not math.isnan(gstates[GS_HOLD_LEFT, i]):
            _hold_tick(gstates, i, waypoints, dt)
        if gstates[GS_HOVER, i] == 0.0:
            if not _routine(cfg, gstates, i):
                _begin(cfg, gstates, i, waypoints, meas, dt)
            elif ghost:
                _ghost(cfg, gstates, i, meas, dt)
        hovering |= gstates[GS_HOVER, i] != 0.0
    if not ghost:
        for i in range(n):
            _dynamic(cfg, gstates, i, meas, dt)
    if hovering:
        for i in range(n):
            _hover(cfg, gstates, i, waypoints, meas, dt)
    for i in range(n):
        _setpoints(cfg, gstates, i, meas, dt, setps)


@kernel
def guidance_step(cfg: np.ndarray, gstate: np.ndarray, waypoints: np.ndarray, meas: np.ndarray,
                  dt: float, setp_out: np.ndarray) -> None:
    """One guidance tick: the LLC setpoints for this measurement into setp_out."""
    guidance_step_columns(cfg, column(gstate), waypoints, column(meas), dt, column(setp_out))
