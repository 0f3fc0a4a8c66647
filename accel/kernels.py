"""The decorators of the controller kernels, and `column`.

`kernel` is numba's njit with an on-disk cache and without the runtime's reference counting
(`accel.numba_internals.NO_REFCOUNT`):
the kernels never allocate, and the atomic reference-count updates numba otherwise makes on
every array passed to a helper cost more than the arithmetic itself (measured: a guidance tick
went from about 370 ns to 160 ns). Division follows IEEE (error_model="numpy": no
ZeroDivisionError branch, which would keep a loop off SIMD lanes). Kernels compiled this way
are called from Python or from ordinary @njit code as usual; numba itself is imported only when
one is first needed (accel.jit).

`lane_kernel` is a `kernel` that numba inlines into its callers: the branch-free steps that the
loops over airships run on SIMD lanes (`control.llc.llc_step_columns`,
`control.guidance.guidance_step_columns`). `column` makes one airship's array the one column
of such a many-airship array.
"""

from accel.jit import njit
from accel.numba_internals import NO_REFCOUNT

kernel = njit(cache=True, **NO_REFCOUNT, error_model="numpy")
lane_kernel = njit(cache=True, **NO_REFCOUNT, error_model="numpy", inline="always")


@lane_kernel
def column(a):
    """A one-airship array as the one column of a many-airship array (a view)."""
    return a.reshape((a.size, 1))
