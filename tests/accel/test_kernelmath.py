"""accel.lanemath: atan2, asin, sincos and exp within 1-3 ulp of libm, IEEE edge cases, and loops over them that
LLVM runs on SIMD lanes."""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from accel.jit import numba
from accel.lanemath import asin, atan2, exp, sincos
from sim.plant import measure_columns


def ulps(value: float, reference: float) -> float:
    return abs(value - reference) / math.ulp(reference) if reference else abs(value) / math.ulp(1.0)


@settings(max_examples=500, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False), st.floats(-1e6, 1e6, allow_nan=False))
def test_atan2_is_within_2_ulp_of_libm(y, x):
    assert ulps(atan2(y, x), math.atan2(y, x)) <= 2.0


@pytest.mark.parametrize("y, x", [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (-0.0, -1.0),
                                  (1.0, 0.0), (-1.0, -0.0), (math.inf, 1.0), (1.0, -math.inf),
                                  (-1.0, math.inf), (1e-300, 1e300), (1e300, -1e-300)])
def test_atan2_keeps_libm_edge_cases(y, x):
    assert atan2(y, x) == math.atan2(y, x)
    assert math.copysign(1.0, atan2(y, x)) == math.copysign(1.0, math.atan2(y, x))


@pytest.mark.parametrize("y, x", [(math.nan, 1.0), (1.0, math.nan), (math.nan, math.nan)])
def test_atan2_of_nan_is_nan(y, x):
    assert math.isnan(atan2(y, x))


@settings(max_examples=300, deadline=None)
@given(st.floats(-1.0, 1.0))
def test_asin_is_within_3_ulp_of_libm(s):
    assert ulps(asin(s), math.asin(s)) <= 3.0


@settings(max_examples=500, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_sincos_is_within_2_ulp_of_libm(x):
    """Within 2 ulp of the value, or of 1 where the value nears 0 (as libm's own error is)."""
    for value, reference in zip(sincos(x), (math.sin(x), math.cos(x))):
        scale = math.ulp(1.0) if abs(reference) < 1e-3 else math.ulp(reference)
        assert abs(value - reference) <= 2 * scale


@settings(max_examples=500, deadline=None)
@given(st.floats(-708.0, 708.0))
def test_exp_is_within_1_ulp_of_libm(x):
    assert ulps(exp(x), math.exp(x)) <= 1.0


def test_exp_beyond_708_is_taken_at_708():
    assert exp(-1000.0) == exp(-708.0) == pytest.approx(math.exp(-708.0), rel=1e-15)
    assert exp(0.0) == 1.0


def atan2_and_asin_of_arrays(y, x, out):
    for i in range(x.size):
        s, c = sincos(x[i])
        out[i] = atan2(y[i], x[i]) + asin(0.25 * y[i]) + s * c + exp(-x[i])


def packed_double_ops(func, *args) -> int:
    """Packed-double instructions in the machine code of `func` compiled for `args` with
    error_model="numpy" (afresh: numba shows no cached kernel's code)."""
    kernel = numba().njit(error_model="numpy")(func)
    kernel(*args)
    return len(re.findall(r"\b\w+pd\s", kernel.inspect_asm(kernel.signatures[0])))


def test_loops_over_them_run_on_simd_lanes():
    """What they are for: no libm call or branch stops LLVM's loop vectoriser (packed-double
    instructions), as in the airships' measurement loop (sim.plant)."""
    y, x, out = np.linspace(-3, 3, 64), np.linspace(2, -2, 64), np.empty(64)
    assert packed_double_ops(atan2_and_asin_of_arrays, y, x, out) > 20
    np.testing.assert_allclose(out, np.arctan2(y, x) + np.arcsin(0.25 * y) + np.sin(x) * np.cos(x) + np.exp(-x),
                               rtol=0, atol=4e-15)
    states = np.tile(np.r_[0, 0, 0, 1.0, np.zeros(9)][:, None], (1, 8))
    assert packed_double_ops(measure_columns.py_func, states, np.empty((12, 8))) > 20
