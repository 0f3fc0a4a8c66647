"""Live MAVLink: the ground station's link to a vehicle, and the vehicle side the SITL uses.

dialect (ids, modes), decoder (messages -> samples, counters), encoder (samples -> messages),
params (gain parameter names), mission (mission protocol), manual (MANUAL_CONTROL scaling),
tlog (raw-link recording), link (MavlinkLink: the ground station's end).
"""
