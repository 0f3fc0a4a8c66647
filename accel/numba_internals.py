"""The private numba internals the project relies on, each kept for what it buys on a figure a
user sees (measured with `farm-bench`, paired against the code without it, on the 2-core
machine of the README's performance table). Nothing else of numba's private API is used.
"""

from __future__ import annotations

import contextlib
from typing import Any, Iterator

# njit's private `_nrt=False`: no reference counting in the controller, dynamics and compiled
# flight kernels (accel.kernels, sim.dynamics, flight.compiled). The per-airship views they
# make would otherwise each cost atomic reference-count updates. Buys `airship-gs montecarlo`
# of the Table 3-2 mission, 1,000 runs, 22 % of its wall time (112,000 against 90,000
# airship-seconds per second); nothing measurable on `simulate` (+2 %), so the CSV kernels go
# without it.
NO_REFCOUNT: dict[str, Any] = {"_nrt": False}


@contextlib.contextmanager
def releasing_the_gil(compiler: Any) -> Iterator[None]:
    """Make numba.pycc's Python wrappers release the GIL around each call, as `nogil=True`
    kernels do under the JIT (pycc has no option for it; it compiles every export with a fresh
    `compiler.Flags()`, whose `release_gil` is nogil's). Buys `airship-gs montecarlo` of the
    Table 3-2 mission, 1,000 runs, 89 % of its wall time on two cores: without it the groups of
    airships, one thread each, fly one after the other (114,000 against 55,000 airship-seconds
    per second)."""
    plain = compiler.Flags

    def flags() -> Any:
        made = plain()
        made.release_gil = True
        return made

    compiler.Flags = flags
    try:
        yield
    finally:
        compiler.Flags = plain
