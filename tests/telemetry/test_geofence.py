"""telemetry.geofence: the model, QGroundControl's plan section and MAVLink fence items."""

import math

import numpy as np
import pytest

from control.geofence import F_KIND, F_SHAPE, KIND_CIRCLE_OUT, KIND_POLYGON_IN, fence_allows
from telemetry.geofence import (
    GeofenceError,
    fence_from_items,
    fence_items,
    geofence_from_plan,
    geofence_to_plan,
    parse_geofence,
)
from telemetry.mavlink.dialect import mavlink as M

ORIGIN = (45.5048, -73.5772, 30.0)
# QGroundControl's own plan (its test plan's geoFence section, version 2): an inclusion polygon,
# an exclusion polygon and an exclusion circle, near the origin.
QGC_FENCE = {
    "circles": [{"circle": {"center": [45.5050, -73.5770], "radius": 8.5}, "inclusion": False, "version": 1}],
    "polygons": [
        {"inclusion": True, "version": 1,
         "polygon": [[45.5043, -73.5780], [45.5053, -73.5780], [45.5053, -73.5764], [45.5043, -73.5764]]},
        {"inclusion": False, "version": 1,
         "polygon": [[45.5046, -73.5776], [45.5047, -73.5776], [45.5047, -73.5775]]},
    ],
    "version": 2,
}


def test_the_plan_section_becomes_ned_metres_and_goes_back_to_the_same_degrees():
    fence = geofence_from_plan(QGC_FENCE, ORIGIN)
    assert [p.inclusion for p in fence.polygons] == [True, False]
    assert len(fence.polygons[0].vertices) == 4 and fence.circles[0].radius_m == 8.5
    n, e = fence.polygons[0].vertices[0]
    assert n == pytest.approx(-55.6, abs=0.2) and e == pytest.approx(-62.4, abs=0.2)  # 0.0005 deg S, 0.0008 deg W
    back = geofence_to_plan(fence, ORIGIN)
    assert back["version"] == 2 and back["circles"][0]["inclusion"] is False
    for got, want in zip(back["polygons"][0]["polygon"], QGC_FENCE["polygons"][0]["polygon"]):
        assert got == pytest.approx(want, abs=1e-9)
    assert back["circles"][0]["circle"]["center"] == pytest.approx([45.5050, -73.5770], abs=1e-9)


def test_an_origin_object_with_lat_lon_alt_is_the_same_as_a_tuple():
    class Origin:
        lat_deg, lon_deg, alt_m = ORIGIN

    assert geofence_from_plan(QGC_FENCE, Origin()) == geofence_from_plan(QGC_FENCE, ORIGIN)


@pytest.mark.parametrize(("section", "message"), [
    ({"version": 1, "polygons": []}, "geoFence.version"),
    ({"polygons": [{"inclusion": True, "polygon": [[45.5, -73.5], [45.5001, -73.5]]}]}, r"geoFence.polygons\[0\].vertices: must have at least 3"),
    ({"polygons": [{"inclusion": True, "polygon": [[45.5, -73.5], [95, -73.5], [45.5, -73.6]]}]},
     r"geoFence.polygons\[0\].polygon\[1\]"),
    ({"polygons": [{"inclusion": "yes", "polygon": []}]}, r"geoFence.polygons\[0\].inclusion"),
    ({"circles": [{"circle": {"center": [45.5, -73.5], "radius": 0}, "inclusion": True}]},
     r"geoFence.circles\[0\].radius_m"),
    ({"circles": [{"circle": {"center": [45.5, -73.5]}}]}, r"geoFence.circles\[0\].circle.radius"),
    ({"polygons": [{"inclusion": True, "polygon": [[45.5, -73.5], [45.5001, -73.5], [45.5002, -73.5]]}]},
     "no area"),
    ([], "geoFence: expected an object"),
])
def test_a_bad_plan_section_is_refused_naming_its_key(section, message):
    with pytest.raises(GeofenceError, match=message):
        geofence_from_plan(section, ORIGIN)


def test_the_model_is_strict():
    fence = parse_geofence({"circles": [{"inclusion": True, "center": [0, 0], "radius_m": 20}]})
    assert fence.circles[0].radius_m == 20.0 and not fence.is_empty()
    assert parse_geofence({}).is_empty()
    for bad, where in [({"circles": [{"inclusion": True, "center": [0, 0], "radius": 20}]}, r"circles\[0\].radius"),
                       ({"polygons": [{"inclusion": True, "vertices": [[0, 0], [1, 0], [math.nan, 1]]}]},
                        r"polygons\[0\].vertices\[2\]\[0\]"),
                       ({"circles": [{"inclusion": True, "center": [0, 200000], "radius_m": 1}]}, r"circles\[0\].center"),
                       ({"fences": []}, "fences")]:
        with pytest.raises(GeofenceError, match=where):
            parse_geofence(bad)


def test_mavlink_fence_items_round_trip_in_the_fence_commands():
    fence = geofence_from_plan(QGC_FENCE, ORIGIN)
    items = fence_items(fence, ORIGIN)
    assert [i.seq for i in items] == list(range(8))
    assert [i.command for i in items] == [M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION] * 4 + [
        M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION] * 3 + [M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert [i.param1 for i in items] == [4.0] * 4 + [3.0] * 3 + [8.5]
    assert items[0].x == 455043000 and items[0].y == -735780000 and items[0].frame == M.MAV_FRAME_GLOBAL
    back = fence_from_items(items, ORIGIN)
    assert [p.inclusion for p in back.polygons] == [True, False] and back.circles[0].radius_m == 8.5
    for a, b in zip(back.polygons[0].vertices, fence.polygons[0].vertices):
        assert a == pytest.approx(b, abs=0.01)  # 1e-7 deg on the wire: about 1 cm


def test_incomplete_or_foreign_fence_items_are_refused():
    items = fence_items(geofence_from_plan(QGC_FENCE, ORIGIN), ORIGIN)
    with pytest.raises(GeofenceError, match="fence item 0: a polygon of 4"):
        fence_from_items(items[:3], ORIGIN)
    waypoint = items[0].__class__(0, 0, M.MAV_CMD_NAV_WAYPOINT, 0, 0, 0.0)
    with pytest.raises(GeofenceError, match="fence item 0: command 16"):
        fence_from_items([waypoint], ORIGIN)


def test_the_kernel_array_has_one_row_per_vertex_and_circle_and_tests_as_the_shapes_say():
    fence = geofence_from_plan(QGC_FENCE, ORIGIN)
    rows = fence.to_array()
    assert rows.shape == (8, 5) and rows.flags.c_contiguous
    assert list(rows[:, F_SHAPE]) == [0] * 4 + [1] * 3 + [2]
    assert rows[0, F_KIND] == KIND_POLYGON_IN and rows[7, F_KIND] == KIND_CIRCLE_OUT
    assert fence.shape_names() == ["inclusion polygon 0", "exclusion polygon 1", "exclusion circle 0"]
    assert fence_allows(rows, 0.0, 0.0)
    center = fence.circles[0].center
    assert not fence_allows(rows, center[0], center[1])  # in the exclusion circle
    assert not fence_allows(rows, -100.0, 0.0)  # south of the inclusion polygon
    assert np.array_equal(parse_geofence({}).to_array(), np.zeros((0, 5)))


def test_the_fence_numbers_written_out_are_mavlinks_and_a_scenario_does_not_import_pymavlink():
    import subprocess
    import sys

    from telemetry import geofence

    assert geofence.FENCE_FRAME == M.MAV_FRAME_GLOBAL and geofence.FENCE_MISSION_TYPE == M.MAV_MISSION_TYPE_FENCE
    assert geofence.POLYGON_COMMANDS == {True: M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                         False: M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
    assert geofence.CIRCLE_COMMANDS == {True: M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                                        False: M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION}
    loaded = subprocess.run([sys.executable, "-c", "import sys, flight.scenario_run; "
                             "print(sorted(m for m in sys.modules if m.startswith(('pymavlink', 'pymap3d'))))"],
                            capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "[]"  # simulate's start-up stays without them
