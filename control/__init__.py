"""The flight software of the Mk-II ALTAV (thesis Ch. 3, sec 4.2.5-4.2.8): pure, no I/O, no clock.

- `layout`: index constants and units of the flat float64 arrays the kernels share.
- `gains`: Table 3-1 presets (thesis units at the edge), validation, the SI parameter array.
- `llc`: the five-loop PID low-level controller and the yaw-rate loop (numba kernels).
- `allocation`: per-thruster demands (eq 3.1, 3.2 and analogues) and eq 3.3-3.4.
- `guidance`, `guidance_laws`: dynamics-based (sec 3.3.2) and ghost-vehicle (sec 3.3.1) guidance.
- `frozen`: the frozen-thrust average of sec 4.2.7-4.2.8.
- `controller`: `FlightController`, the modes, events and gain management over the kernels.
"""
