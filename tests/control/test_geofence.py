"""control.geofence: the kernel's fence array and its point-in-fence tests."""

import numpy as np

from control.geofence import (
    FENCE_LOOKAHEAD_S,
    NO_FENCE,
    breached_shape,
    fence_allows,
    fence_breached,
    fence_rows,
)

SQUARE = [[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]]
NOTCH = [[10.0, 10.0], [20.0, 10.0], [15.0, 30.0]]  # an exclusion triangle inside the square


def test_inside_an_inclusion_polygon_and_outside_its_exclusions():
    fence = fence_rows([(True, SQUARE), (False, NOTCH)], [(False, [-30.0, -30.0], 5.0)])
    assert fence_allows(fence, 0.0, 0.0)
    assert not fence_allows(fence, 60.0, 0.0)  # outside the square
    assert not fence_allows(fence, 15.0, 15.0)  # in the triangle
    assert fence_allows(fence, 15.0, 35.0)  # beside it
    assert not fence_allows(fence, -31.0, -28.0)  # in the circle
    assert fence_allows(fence, -30.0, -24.0)


def test_several_inclusion_areas_allow_their_union_and_no_fence_allows_everything():
    fence = fence_rows([(True, SQUARE)], [(True, [100.0, 0.0], 20.0)])
    assert fence_allows(fence, 0.0, 0.0) and fence_allows(fence, 110.0, 0.0)
    assert not fence_allows(fence, 75.0, 40.0)
    assert fence_allows(NO_FENCE, 1e5, -1e5)
    only_exclusion = fence_rows([], [(False, [0.0, 0.0], 10.0)])
    assert fence_allows(only_exclusion, 50.0, 50.0) and not fence_allows(only_exclusion, 1.0, 1.0)


def test_a_concave_polygon():
    ell = [[0.0, 0.0], [40.0, 0.0], [40.0, 10.0], [10.0, 10.0], [10.0, 40.0], [0.0, 40.0]]
    fence = fence_rows([(True, ell)], [])
    assert fence_allows(fence, 5.0, 35.0) and fence_allows(fence, 35.0, 5.0)
    assert not fence_allows(fence, 30.0, 30.0)


def test_a_breach_is_now_or_within_the_lookahead_at_the_ground_velocity():
    fence = fence_rows([(True, SQUARE)], [])
    assert not fence_breached(fence, 40.0, 0.0, 0.0, 0.0)
    speed = 10.0 / FENCE_LOOKAHEAD_S  # reaches the edge at 50 m in exactly the lookahead
    assert not fence_breached(fence, 40.0, 0.0, 0.99 * speed, 0.0)
    assert fence_breached(fence, 40.0, 0.0, 1.01 * speed, 0.0)
    assert not fence_breached(fence, 40.0, 0.0, -5.0, 0.0)  # flying away from the edge
    assert fence_breached(fence, 55.0, 0.0, -1.0, 0.0)  # outside already
    assert not fence_breached(NO_FENCE, 1e5, 0.0, 10.0, 0.0)


def test_the_breached_shape_is_the_exclusion_area_entered_or_the_inclusion_area_left():
    fence = fence_rows([(True, SQUARE), (False, NOTCH)], [(False, [-30.0, -30.0], 5.0)])
    assert breached_shape(fence, 0.0, 0.0) == -1
    assert breached_shape(fence, 15.0, 15.0) == 1
    assert breached_shape(fence, -30.0, -30.0) == 2
    assert breached_shape(fence, 80.0, 0.0) == 0
    assert np.array_equal(fence[:, 1], [0, 0, 0, 0, 1, 1, 1, 2])
