"""Geofences as the guidance kernel reads them, and the point-in-fence test (pure, numba).

A fence is one float64 array f8[m, FENCE_COLS], one row per polygon vertex or circle, local NED
metres about the mission origin:
    F_KIND    KIND_POLYGON_IN, KIND_POLYGON_OUT, KIND_CIRCLE_IN or KIND_CIRCLE_OUT
    F_SHAPE   the shape's index: a polygon's vertices are consecutive rows with the same index
    F_NORTH, F_EAST   a vertex, or a circle's centre [m]
    F_RADIUS  a circle's radius [m] (0 for a vertex)
An empty fence (0 rows, `NO_FENCE`) allows everything. `fence_rows` builds the array from plain
shapes (telemetry.geofence.Geofence.to_array gives it for a stored fence).

A position is inside the fence when it is inside at least one inclusion shape (if there is
any) and inside no exclusion shape (PX4's rule for several areas; a point on an edge counts as
inside the shape). `fence_breached` is what the guidance tests each tick: the position now, and
where the ground velocity takes it in FENCE_LOOKAHEAD_S (the margin: the airship is held before
it crosses).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from accel.kernels import kernel

F_KIND, F_SHAPE, F_NORTH, F_EAST, F_RADIUS = range(5)
FENCE_COLS = 5
KIND_POLYGON_IN, KIND_POLYGON_OUT, KIND_CIRCLE_IN, KIND_CIRCLE_OUT = 0.0, 1.0, 2.0, 3.0
KINDS = (KIND_POLYGON_IN, KIND_POLYGON_OUT, KIND_CIRCLE_IN, KIND_CIRCLE_OUT)
FENCE_LOOKAHEAD_S = 3.0
"""The breach margin: a position the ground velocity reaches within this time counts too [s]."""

NO_FENCE = np.zeros((0, FENCE_COLS))


def fence_rows(polygons: Iterable[tuple[bool, Sequence[Sequence[float]]]],
               circles: Iterable[tuple[bool, Sequence[float], float]]) -> np.ndarray:
    """The kernel's fence array of polygons (inclusion, [[N, E], ...]) and circles (inclusion,
    [N, E], radius m); polygons first, shapes numbered in order."""
    rows: list[list[float]] = []
    shape = 0
    for inclusion, vertices in polygons:
        kind = KIND_POLYGON_IN if inclusion else KIND_POLYGON_OUT
        rows += [[kind, shape, float(v[0]), float(v[1]), 0.0] for v in vertices]
        shape += 1
    for inclusion, center, radius in circles:
        kind = KIND_CIRCLE_IN if inclusion else KIND_CIRCLE_OUT
        rows.append([kind, shape, float(center[0]), float(center[1]), float(radius)])
        shape += 1
    return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(len(rows), FENCE_COLS))


def checked_fence(fence) -> np.ndarray:
    """A fence array as the kernel reads it (C-contiguous float64 (m, FENCE_COLS), finite, known
    kinds, circles of positive radius; None or no rows: NO_FENCE); ValueError naming `fence` when not."""
    if fence is None or len(fence) == 0:
        return NO_FENCE
    arr = np.ascontiguousarray(fence, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != FENCE_COLS:
        raise ValueError(f"fence: need rows of {FENCE_COLS} numbers (control.geofence), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or not np.all(np.isin(arr[:, F_KIND], KINDS)):
        raise ValueError("fence: every number must be finite and every kind one of control.geofence's")
    circle = np.isin(arr[:, F_KIND], (KIND_CIRCLE_IN, KIND_CIRCLE_OUT))
    if np.any(arr[circle, F_RADIUS] <= 0.0):
        raise ValueError("fence: a circle's radius must be > 0")
    return arr


def shape_names(fence: np.ndarray) -> list[str]:
    """How each shape of a fence array (by its F_SHAPE index) is named to the operator, e.g.
    "inclusion polygon 0", "exclusion circle 1" (counted per polygons and per circles)."""
    names: list[str] = []
    counts = {"polygon": 0, "circle": 0}
    for shape in np.unique(fence[:, F_SHAPE]):
        kind = fence[np.flatnonzero(fence[:, F_SHAPE] == shape)[0], F_KIND]
        form = "circle" if kind in (KIND_CIRCLE_IN, KIND_CIRCLE_OUT) else "polygon"
        side = "inclusion" if kind in (KIND_POLYGON_IN, KIND_CIRCLE_IN) else "exclusion"
        names.append(f"{side} {form} {counts[form]}")
        counts[form] += 1
    return names


@kernel
def _in_polygon(fence: np.ndarray, first: int, last: int, north: float, east: float) -> bool:
    """Crossing-number test of rows first..last (one polygon's vertices, closed implicitly)."""
    inside = False
    j = last
    for i in range(first, last + 1):
        ni, ei, nj, ej = fence[i, F_NORTH], fence[i, F_EAST], fence[j, F_NORTH], fence[j, F_EAST]
        if (ei > east) != (ej > east):
            at = ni + (east - ei) * (nj - ni) / (ej - ei)
            if north < at:
                inside = not inside
        j = i
    return inside


@kernel
def fence_allows(fence: np.ndarray, north: float, east: float) -> bool:
    """True when (north, east) [m] is inside the fence (see the module's rule)."""
    m = fence.shape[0]
    had_inclusion, in_inclusion = False, False
    first = 0
    while first < m:
        last = first
        while last + 1 < m and fence[last + 1, F_SHAPE] == fence[first, F_SHAPE]:
            last += 1
        kind = fence[first, F_KIND]
        if kind == KIND_CIRCLE_IN or kind == KIND_CIRCLE_OUT:
            dn, de = north - fence[first, F_NORTH], east - fence[first, F_EAST]
            inside = dn * dn + de * de <= fence[first, F_RADIUS] * fence[first, F_RADIUS]
        else:
            inside = _in_polygon(fence, first, last, north, east)
        if kind == KIND_POLYGON_IN or kind == KIND_CIRCLE_IN:
            had_inclusion = True
            in_inclusion = in_inclusion or inside
        elif inside:
            return False
        first = last + 1
    return in_inclusion or not had_inclusion


@kernel
def fence_breached(fence: np.ndarray, north: float, east: float, vn: float, ve: float) -> bool:
    """True when the position (north, east) [m], or where the ground velocity (vn, ve) [m/s]
    takes it in FENCE_LOOKAHEAD_S, is outside the fence."""
    if fence.shape[0] == 0:
        return False
    ahead_n, ahead_e = north + vn * FENCE_LOOKAHEAD_S, east + ve * FENCE_LOOKAHEAD_S
    return not (fence_allows(fence, north, east) and fence_allows(fence, ahead_n, ahead_e))


def breached_shape(fence: np.ndarray, north: float, east: float) -> int:
    """The index of the shape that puts (north, east) outside the fence: the exclusion area it
    is in, else the first inclusion area (it is in none); -1 when it is inside."""
    if fence_allows(fence, north, east):
        return -1
    inclusions = []
    for shape in np.unique(fence[:, F_SHAPE]):
        rows = np.flatnonzero(fence[:, F_SHAPE] == shape)
        one = np.ascontiguousarray(fence[rows])
        one[:, F_KIND] = np.where(one[:, F_KIND] == KIND_POLYGON_OUT, KIND_POLYGON_IN,
                                  np.where(one[:, F_KIND] == KIND_CIRCLE_OUT, KIND_CIRCLE_IN, one[:, F_KIND]))
        excluded = fence[rows[0], F_KIND] in (KIND_POLYGON_OUT, KIND_CIRCLE_OUT)
        if excluded and fence_allows(one, north, east):
            return int(shape)
        if not excluded:
            inclusions.append(int(shape))
    return inclusions[0] if inclusions else -1
