"""The decorators of the controller kernels.

`kernel` is numba's njit with an on-disk cache and without the runtime's reference counting:
the kernels never allocate, and the atomic reference-count updates numba otherwise makes on
every array passed to a helper cost more than the arithmetic itself (measured: a guidance tick
went from about 370 ns to 160 ns). Division follows IEEE (error_model="numpy": no
ZeroDivisionError branch, which would keep a loop off SIMD lanes). Kernels compiled this way
are called from Python or from ordinary @njit code as usual; numba itself is imported only when
one is first needed (lazyjit).

`lane_kernel` is a `kernel` that numba inlines into its callers: the branch-free steps that the
loops over airships run on SIMD lanes (`control.llc.llc_step_columns`).
"""

from lazyjit import njit

kernel = njit(cache=True, _nrt=False, error_model="numpy")
lane_kernel = njit(cache=True, _nrt=False, error_model="numpy", inline="always")
