"""Elementary functions for numba kernels that run on SIMD lanes: no libm call and no branch on
the value, so a loop over airships that calls them (inlined, compiled with
error_model="numpy") is vectorised by LLVM, where libm's scalar calls and branches are not.

Within 2 ulp of libm for the arguments the kernels pass (finite ones); NaN propagates.
Importing it also lets LLVM's vectoriser check many address ranges for overlap: the loops over
airships read and write many rows of few arrays, and with its default limits they stay scalar.
Depends on nothing of this project: sim and control both use it.
"""

from __future__ import annotations

import math

from accel.jit import llvm_option, njit

for _option in ("-runtime-memory-check-threshold=100000", "-memory-check-merge-threshold=100000",
                "-vectorize-memory-check-threshold=100000"):
    llvm_option(_option)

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
    z = (small - big if reduce else small) / (small + big if reduce else (big if big > 0.0 else 1.0))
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



# fdlibm's kernel polynomials of sin and cos on |r| <= pi/4 (k_sin.c, k_cos.c).
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
# pi/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_2t): k * the first is exact for |k| < 2^20.
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21


@lane
def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x) for |x| < 1e5 [rad], within 2 ulp (of 1 where the value nears 0): x = k pi/2
    + r with |r| <= pi/4 (Cody and Waite's reduction), fdlibm's polynomials on r, the quadrant
    k mod 4 by selection."""
    k = math.floor(x * (2.0 / math.pi) + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s1, s2, s3, s4, s5, s6 = _S
    c1, c2, c3, c4, c5, c6 = _C
    sin_r = r + r * z * (s1 + z * (s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)))))
    cos_r = (1.0 - 0.5 * z) + z * z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))))
    quadrant = k - 4.0 * math.floor(0.25 * k)
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    sin_x, cos_x = (cos_r, sin_r) if odd else (sin_r, cos_r)
    return (-sin_x if quadrant >= 2.0 else sin_x,
            -cos_x if (quadrant == 1.0) | (quadrant == 2.0) else cos_x)


_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # fdlibm's ln 2
_EXP = tuple(1.0 / math.factorial(k) for k in range(14))  # Taylor to r^13: below 5e-18 on |r| < 0.35


@lane
def exp(x: float) -> float:
    """e^x within 1 ulp for |x| <= 708 (beyond, x is taken as +-708): x = k ln 2 + r with
    |r| <= ln(2)/2, a Taylor polynomial for e^r, and 2^k as the product of the powers 2^(+-2^j)
    that k's bits select (exact), in place of libm's bit manipulation."""
    x = min(max(x, -708.0), 708.0)
    k = math.floor(x * (1.0 / math.log(2.0)) + 0.5)
    r = (x - k * _LN2_HI) - k * _LN2_LO
    p = _EXP[13]
    for c in _EXP[12::-1]:
        p = p * r + c
    scale = 2.0 if k >= 0.0 else 0.5
    bits = abs(k)
    for _ in range(10):  # |k| <= 1022 < 2^10
        half = math.floor(0.5 * bits)
        p = p * scale if bits - 2.0 * half == 1.0 else p
        scale, bits = scale * scale, half
    return p
