"""Elementary functions for numba kernels that run on SIMD lanes: no libm call and no branch on
the value, so a loop over airships that calls them (inlined, compiled with
error_model="numpy") is vectorised by LLVM, where libm's scalar calls and branches are not.

Within 2 ulp of libm for the arguments the kernels pass (finite ones); NaN propagates.
Depends on nothing of this project: sim and control both use it.
"""

from __future__ import annotations

import math

from lazyjit import njit

lane = njit(cache=True, inline="always", error_model="numpy")

# fdlibm's atan polynomial (s_atan.c, Sun Microsystems): atan(z) = z - z*(s1 + s2), |z| < 7/16.
_AT = (3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
       -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
       6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
       -3.65315727442169155270e-02, 1.62858201153657823623e-02)
_PI_4_HI, _PI_4_LO = 7.85398163397448278999e-01, 3.06161699786838301793e-17  # pi/4 = hi + lo
_TAN_PI_8 = 0.41421356237309503


@lane
def atan2(y: float, x: float) -> float:
    """atan2(y, x) [rad] within 2 ulp of libm's; signed zeros, one infinite argument and NaN as
    IEEE says (both infinite: NaN).

    t = min(|x|, |y|) / max(|x|, |y|) is reduced about 1 when above tan(pi/8),
    atan(t) = pi/4 + atan((t - 1)/(t + 1)), in one division; fdlibm's polynomial does the rest,
    and the octant adds a multiple of pi/4.
    """
    ax, ay = abs(x), abs(y)
    big, small = max(ax, ay), min(ax, ay)
    reduce = small > _TAN_PI_8 * big
    z = (small - big if reduce else small) / (small + big if reduce else max(big, 1e-300))
    zz = z * z
    w = zz * zz
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10 = _AT
    s1 = zz * (a0 + w * (a2 + w * (a4 + w * (a6 + w * (a8 + w * a10)))))
    s2 = w * (a1 + w * (a3 + w * (a5 + w * (a7 + w * a9))))
    # the angle is k pi/4 -+ (z - z (s1 + s2)), by octant; k pi/4 is k (hi + lo), k*hi exact
    steep, behind = ay > ax, math.copysign(1.0, x) < 0.0
    sign = -1.0 if steep != behind else 1.0
    k = (2.0 if steep else (4.0 if behind else 0.0)) + sign * (1.0 if reduce else 0.0)
    angle = k * _PI_4_HI + (k * _PI_4_LO + sign * (z - z * (s1 + s2)))
    return math.nan if x != x or y != y else math.copysign(angle, y)


@lane
def asin(s: float) -> float:
    """asin(s) [rad] for |s| <= 1: atan2(s, sqrt((1 - s)(1 + s)))."""
    return atan2(s, math.sqrt((1.0 - s) * (1.0 + s)))

