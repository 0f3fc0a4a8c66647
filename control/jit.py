"""The one decorator of the controller kernels.

`kernel` is numba's njit with an on-disk cache and without the runtime's reference counting:
the kernels never allocate, and the atomic reference-count updates numba otherwise makes on
every array passed to a helper cost more than the arithmetic itself (measured: a guidance tick
went from about 370 ns to 160 ns). Kernels compiled this way are called from Python or from
ordinary @njit code as usual; numba itself is imported only when one is first needed (lazyjit).
"""

from lazyjit import njit

kernel = njit(cache=True, _nrt=False)
