"""Scenario documents more than one test module flies."""

SHORT_SQUARE = {
    "name": "short square", "duration_s": 70, "seed": 2,
    "initial": {"height_m": 0.0},
    "phases": [
        {"at_s": 0, "mode": "closed_loop", "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0,
                                                         "u_mps": 0, "height_m": 4}},
        {"at_s": 10, "mode": "waypoint", "waypoints": [[0, 0, -4], [0, 15, -4], [15, 15, -4]]},
    ],
}
"""A climb to 4 m, then two legs of 15 m: a mission flown in seconds."""
