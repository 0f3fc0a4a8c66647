"""The flight-log sample fields (shared/spec/flight-log-columns.md).

One list, used by the simulator's output, the database, the WebSocket stream, the CSV
download and `airship-gs simulate --csv`. Angles are in degrees here (the operators' unit);
everything else is SI.
"""

THRUSTERS = (1, 2, 3, 4)

COLUMNS: tuple[str, ...] = (
    "t_s",
    "mode",
    "north_m", "east_m", "down_m",
    "height_m",
    "u_mps", "v_mps", "w_mps",
    "vn_mps", "ve_mps", "vd_mps",
    "roll_deg", "pitch_deg", "yaw_deg",
    "p_dps", "q_dps", "r_dps",
    "roll_d_deg", "pitch_d_deg", "yaw_d_deg", "u_d_mps", "height_d_m", "yaw_rate_d_dps",
    *(f"thrust{i}_n" for i in THRUSTERS),
    *(f"thrust{i}_cmd_n" for i in THRUSTERS),
    *(f"servo{i}_deg" for i in THRUSTERS),
    *(f"servo{i}_cmd_deg" for i in THRUSTERS),
    "fx_thrust_n", "fz_thrust_n",
    "mx_thrust_nm", "my_thrust_nm", "mz_thrust_nm",
    "wind_n_mps", "wind_e_mps", "wind_d_mps",
    "airspeed_mps",
    "xtrack_m", "vtrack_m",
    "wp_index",
    "battery_cpu_v", "battery_motor_v",
    "gps_sats",
)

TEXT_COLUMNS = frozenset({"mode"})
INTEGER_COLUMNS = frozenset({"wp_index", "gps_sats"})
NUMERIC_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c not in TEXT_COLUMNS)
