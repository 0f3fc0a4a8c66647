"""`python -m flight.native [DIR]`: build the kernels `simulate` and `montecarlo` call from Python
ahead of time (`accel.native_build`), so that a headless flight runs without importing numba.

Run by `make`; it rebuilds only when a source the build was compiled from, or numba, has
changed, and then clears numba's JIT cache (kept per file, it would go on serving a kernel
compiled against another module's old callee).
"""

from __future__ import annotations

import sys
from pathlib import Path

from accel.jit import MANIFEST, NATIVE_DIR, Kernel
from accel.native_build import A1, A2, build, clear_jit_cache, is_current


def exports() -> dict[Kernel, str]:
    """The kernels `simulate` and `montecarlo` call from Python, with the signature each is
    built for."""
    from control.guidance import guidance_reset
    from control.llc import llc_reset
    from flight.compiled import fly_group, fly_group_signature
    from sim.frames import euler_to_quaternion
    from sim.noise import uniform_draws
    from sim.plant import measure_truth
    from sim.sensors import sense_columns
    from sim.wind import gust_samples, wind_at
    from telemetry.csvlog import format_block
    return {
        fly_group: fly_group_signature(),
        sense_columns: f"void({A1}, i8, i8, f8, {A2}, {A2}, {A2})",
        measure_truth: f"void({A1}, {A1})",
        euler_to_quaternion: "UniTuple(f8, 4)(f8, f8, f8)",
        llc_reset: f"void({A1}, {A1})",
        guidance_reset: f"void({A1})",
        gust_samples: f"void({A2}, i8, i8, i8, {A2}, {A2}, f8[:,:,::1], f8[:,:,::1])",
        uniform_draws: f"void(i8, {A1}, {A1}, {A2})",
        wind_at: f"void({A2}, f8[:,:,::1], i8, i8, i8, {A2})",
        format_block: f"i8({A2}, i8[::1], i8[:, ::1], u1[::1], i8[::1], u1[::1])",
    }


def main(argv: list[str]) -> None:
    target = Path(argv[0]) if argv else NATIVE_DIR
    if is_current(target):
        (target / MANIFEST).touch()  # for make
        print("native: up to date")
        return
    clear_jit_cache()
    done = build(exports(), target)
    print(f"native: {len(done['exports'])} kernels built ahead of time")


if __name__ == "__main__":
    main(sys.argv[1:])
