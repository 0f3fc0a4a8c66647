"""Index constants of the flat float64 arrays the controller kernels read and write.

Every kernel in `control` works on plain float64 numpy arrays so that the same code runs
for one live vehicle (called from Python at 50 Hz) and for N simulated airships (called from
inside a numba-jitted loop; the `*_columns` kernels take N airships as the columns of
SIZE x N arrays, the index constants then counting rows). The arrays, their sizes and units,
all SI:

measurement  float64[MEAS_SIZE]   what a live vehicle reports
    M_NORTH, M_EAST, M_DOWN      position of the CB in the local NED frame [m]
    M_VN, M_VE, M_VD             ground velocity in NED [m/s]
    M_ROLL, M_PITCH, M_YAW       Z-Y-X Euler angles phi, theta, psi [rad] (eq 2.1)
    M_P, M_Q, M_R                body rates [rad/s]

command      float64[CMD_SIZE]    what the thrusters and servos are told
    C_THRUST + i                 thrust of thruster i+1 [N], 0 <= T <= thrust_max
    C_SERVO + i                  servo angle of thruster i+1 [rad], |alpha| <= pi/2
    Thrusters: 1 front-right, 2 rear-right, 3 rear-left, 4 front-left. A thruster's force in
    the body frame is T*[sin(alpha), 0, -cos(alpha)] (alpha = 0 pushes up, +pi/2 forward).

setpoints    float64[SETP_SIZE]   what the low-level controller tracks
    S_ROLL, S_PITCH, S_YAW       phi_d, theta_d, psi_d [rad] (psi_d may leave +-pi)
    S_U                          forward speed u_d [m/s]
    S_HEIGHT                     height h_d [m] (h = -down)
    S_YAW_RATE                   r_d [rad/s], or NaN when the yaw loop is used

LLC parameters  float64[PARAMS_SIZE]  (built by `control.gains.GainSet.to_params`)
    P_GAIN + 3*loop + term       gain of `loop` (L_*) and `term` (T_P, T_I, T_D), SI per thruster:
                                 angle loops N/rad, N/(rad s), N/(rad/s); speed N/(m/s), N/m,
                                 N/(m/s^2); height N/m, N/(m s), N/(m/s); yaw rate N/(rad/s),
                                 N/rad, N/(rad/s^2)
    P_CUTOFF + filter            low-pass cut-off [Hz] of the derivative signals (F_*)
    P_THRUST_MAX                 thrust limit per thruster [N]
    P_HOVER_TRIM                 default height i-term [N per thruster]

LLC state  float64[LLC_STATE_SIZE]  (built by `control.llc.llc_initial_state`)
    X_ITERM + loop               integrator (i-term) of each loop, as its output [N]
    X_FILT + loop                low-pass filtered derivative of each loop's measurement (SI)
    X_ERR + loop                 the loop's error at the last tick (SI)
    X_OUT + loop                 the loop's output at the last tick [N per thruster]
    X_U_PREV, X_R_PREV           u and r at the last tick (for differencing)
    X_FRESH                      1 until the first tick: filters start from the measurement
    X_YAW_RATE_ON                1 when the yaw-rate loop drove the x channel last tick
    X_LP_DT, X_LP_CUTOFF + f, X_LP_GAIN + f   cache of the filter blend factors for dt, cut-offs

Guidance config  float64[GCFG_SIZE + FENCE_COLS * m]  (built by `control.guidance.GuidanceConfig.to_array`,
                 with a fence by `control.guidance.guidance_array`)
    G_* entries, SI (rad, rad/s, 1/m, 1/s, m, m/s); G_LAW is LAW_DYNAMIC or LAW_GHOST;
    G_TURN_ANTICIPATION is the setting in [0, 1] (0: the law as printed).
    G_FENCE onward: the geofence's m rows (control.geofence, FENCE_COLS each), flattened; none:
    no fence.

Route  float64[n, ROUTE_COLS]  (built by `control.guidance.checked_waypoints`): one row per waypoint
    W_NORTH, W_EAST, W_DOWN   the waypoint, NED [m]
    W_SPEED        u_d [m/s] of the wayline that leaves it (NaN: the setting G_U_D)
    W_HOLD         seconds to hover at it once reached (0: none)
    W_NEXT         the waypoint after it (-1: none, the mission is complete there)

Guidance state  float64[GSTATE_SIZE]  (built by `control.guidance.guidance_initial_state`)
    GS_FRESH       1 until the first tick: setpoints start from the measured state
    GS_TARGET      index of the target waypoint (the active wayline runs from TARGET-1)
    GS_DONE        1 after the last waypoint: hover there
    GS_PSI_D, GS_THETA_D, GS_H_D   the integrated setpoints [rad, rad, m]
    GS_XT, GS_YT, GS_ZT            airship position in the track frame [m] (NaN when done)
    GS_LINE        target index whose wayline geometry is cached in GS_CHI_T, GS_ETA_T,
                   GS_LENGTH [rad, rad, m], GS_ROT + 0..3 (cos/sin chi_t, cos/sin eta_t),
                   GS_W0 + 0..2 (its start, NED m) and GS_DIR + 0..2 (unit vector along it)
    GS_U_D         forward-speed setpoint of the hover after the last waypoint [m/s]
    GS_SPEED_CUT   turn anticipation's cut of u_d, rate-limited as it grows (a fraction)
    GS_HOVER       1 while hovering: after the last waypoint (GS_DONE), in a hold, after a breach
    GS_HOVER_AT + 0..2   where it hovers, NED [m]
    GS_FROM        the waypoint the active wayline starts from
    GS_HOLD_LEFT   seconds left of a hold at the target waypoint (NaN: not holding)
    GS_LEG_U       u_d of the active wayline [m/s] (NaN: the setting G_U_D)
    GS_BREACH      the guidance steps since the geofence breach, the breach's counted (0: none):
                   hovering at GS_SAFE until the mode changes
    GS_SAFE + 0..2 the last measured position inside the fence, NED [m] (NaN before)
    GS_BREACH_AT + 0..3  the breach step's measured N, E [m] and v_N, v_E [m/s] (NaN before)
"""

# measurement
M_NORTH, M_EAST, M_DOWN, M_VN, M_VE, M_VD, M_ROLL, M_PITCH, M_YAW, M_P, M_Q, M_R = range(12)
MEAS_SIZE = 12

# command
N_THRUSTERS = 4
C_THRUST = 0
C_SERVO = 4
CMD_SIZE = 8

# setpoints
S_ROLL, S_PITCH, S_YAW, S_U, S_HEIGHT, S_YAW_RATE = range(6)
SETP_SIZE = 6

# loops and PID terms
L_ROLL, L_PITCH, L_YAW, L_SPEED, L_HEIGHT, L_YAW_RATE = range(6)
N_LOOPS = 6
T_P, T_I, T_D = range(3)

# derivative filters (the field GUI's heading, height and velocity cut-offs, plus attitude)
F_ATTITUDE, F_HEADING, F_HEIGHT, F_VELOCITY = range(4)
N_FILTERS = 4

# LLC parameters
P_GAIN = 0
P_CUTOFF = P_GAIN + 3 * N_LOOPS
P_THRUST_MAX = P_CUTOFF + N_FILTERS
P_HOVER_TRIM = P_THRUST_MAX + 1
PARAMS_SIZE = P_HOVER_TRIM + 1

# LLC state
X_ITERM = 0
X_FILT = X_ITERM + N_LOOPS
X_ERR = X_FILT + N_LOOPS
X_OUT = X_ERR + N_LOOPS
X_U_PREV = X_OUT + N_LOOPS
X_R_PREV = X_U_PREV + 1
X_FRESH = X_R_PREV + 1
X_YAW_RATE_ON = X_FRESH + 1
X_LP_DT = X_YAW_RATE_ON + 1
X_LP_CUTOFF = X_LP_DT + 1
X_LP_GAIN = X_LP_CUTOFF + N_FILTERS
LLC_STATE_SIZE = X_LP_GAIN + N_FILTERS

# guidance config
(G_LAW, G_KP_CHI, G_KP_ETA, G_KP_H, G_CHI_MAX, G_A, G_ETA_MAX, G_B, G_PSI_RATE_MAX,
 G_THETA_RATE_MAX, G_THETA_MAX, G_U_D, G_PHI_D, G_SWITCH_RADIUS, G_LOOKAHEAD,
 G_MIN_GROUND_SPEED, G_TURN_ANTICIPATION) = range(17)
GCFG_SIZE = 17
G_FENCE = GCFG_SIZE  # the fence rows follow the settings

# route (the waypoints with their timeline)
W_NORTH, W_EAST, W_DOWN, W_SPEED, W_HOLD, W_NEXT = range(6)
ROUTE_COLS = 6
LAW_DYNAMIC = 0.0
LAW_GHOST = 1.0

# guidance state
(GS_FRESH, GS_TARGET, GS_DONE, GS_PSI_D, GS_THETA_D, GS_H_D, GS_XT, GS_YT, GS_ZT, GS_LINE,
 GS_CHI_T, GS_ETA_T, GS_LENGTH) = range(13)
GS_ROT = GS_LENGTH + 1
GS_W0 = GS_ROT + 4
GS_DIR = GS_W0 + 3
GS_U_D = GS_DIR + 3  # forward-speed setpoint of the hover after the last waypoint
GS_SPEED_CUT = GS_U_D + 1  # turn anticipation's speed cut, a fraction of u_d (0: none)
GS_HOVER = GS_SPEED_CUT + 1
GS_HOVER_AT = GS_HOVER + 1
GS_FROM = GS_HOVER_AT + 3
GS_HOLD_LEFT = GS_FROM + 1
GS_LEG_U = GS_HOLD_LEFT + 1
GS_BREACH = GS_LEG_U + 1
GS_SAFE = GS_BREACH + 1
GS_BREACH_AT = GS_SAFE + 3
GSTATE_SIZE = GS_BREACH_AT + 4
