"""numba's njit, imported only when a kernel is first needed, and kernels built ahead of time.

Importing numba and loading its first cached kernel take about half a second: more than a
200 s headless flight itself. So `njit(...)` here returns a `Kernel`. numba sees a Kernel as the
dispatcher it stands for and compiles callers against it as usual, but numba is imported only
when a kernel is first called from Python or compiled into a caller.

A kernel that `accel.native_build` compiled ahead of time (numba.pycc, at `make` setup) is
called from Python without numba at all, when the build is as new as the sources it was built
from and the arguments match its exported signature; otherwise the numba dispatcher runs it.
Both are the same LLVM code from the same source: their results are identical.
`AIRSHIP_GS_NATIVE=0` turns the ahead-of-time kernels off.

Depends on nothing of this project: sim, control, telemetry and server all use it.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import sys
import threading
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parent.parent  # the project (source paths are relative to it)
NATIVE_DIR = ROOT / "build" / "native"
MANIFEST = "manifest.json"

_llvm_options: list[str] = []
_llvm_options_applied = 0  # how many of them LLVM has been given
_lock = threading.RLock()  # a server's warm-up thread and its event loop may both reach a kernel first


def numba() -> Any:
    """The numba module, imported on first use, with the LLVM options asked for so far."""
    import numba as module
    _apply_llvm_options()
    return module


def llvm_option(option: str) -> None:
    """An LLVM command-line option for every kernel compiled in this process (given to LLVM at
    once if numba is loaded, else when it is)."""
    _llvm_options.append(option)
    if "numba" in sys.modules:
        _apply_llvm_options()


def _apply_llvm_options() -> None:
    global _llvm_options_applied
    if _llvm_options_applied < len(_llvm_options):
        import llvmlite.binding as llvm
        for option in _llvm_options[_llvm_options_applied:]:
            llvm.set_option("", option)
        _llvm_options_applied = len(_llvm_options)


class _Prange:
    """Stands for numba.prange in a kernel's module until the first dispatcher is made (numba
    recognises prange by identity, so `_install_prange` then puts the real one in its place)."""


prange: Any = _Prange()


def _install_prange() -> None:
    global prange
    real = numba().prange
    for module in list(sys.modules.values()):
        namespace = getattr(module, "__dict__", None)
        if namespace is not None and isinstance(namespace.get("prange"), _Prange):
            namespace["prange"] = real
    prange = real


class Kernel:
    """A function compiled by numba's njit with `options`, on first need."""

    def __init__(self, func: Callable, options: dict[str, Any]) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self._options = options
        self._dispatcher = None
        self.name = f"{func.__module__}.{func.__qualname__}"

    @property
    def dispatcher(self) -> Any:
        """The numba dispatcher (numba imported, and the kernel registered with it, on first use)."""
        if self._dispatcher is None:
            with _lock:
                if isinstance(prange, _Prange):
                    _install_prange()
                if self._dispatcher is None:
                    self._dispatcher = numba().njit(**self._options)(self.py_func)
        return self._dispatcher

    @property
    def _numba_type_(self) -> Any:
        """How numba types this object inside a caller: as its dispatcher."""
        return self.dispatcher._numba_type_

    def __call__(self, *args: Any) -> Any:
        if self._dispatcher is None:
            native = native_kernels().get(self.name)
            if native is not None and native.accepts(args):
                return native.func(*args)
        return self.dispatcher(*args)

    def __getattr__(self, name: str) -> Any:
        """The dispatcher's public attributes (signatures, parallel_diagnostics, ...)."""
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        return f"<Kernel {self.name}>"


# The fastmath flags of the plant's kernels: fused multiply-adds, and no NaN or infinity
# handling. Not reassociation, approximate reciprocals or approximate functions: with those a
# result depends on whether LLVM runs a loop on SIMD lanes and on what it inlined it into (a
# callee loaded from numba's cache is not inlined), so the JIT and the build ahead of time, or
# two cache histories, would fly differently in the last digits.
FASTMATH = {"contract", "nnan", "ninf"}


def njit(**options: Any) -> Callable[[Callable], Kernel]:
    """numba.njit(**options), compiled on first need: `@njit(cache=True)`."""
    return lambda func: Kernel(func, options)


# ----- kernels built ahead of time --------------------------------------------------------------
class NativeKernel:
    """An exported ahead-of-time kernel and the argument types it was compiled for."""

    def __init__(self, func: Callable, args: list[dict[str, Any]]) -> None:
        self.func, self.args = func, [_checker(spec) for spec in args]

    def accepts(self, values: tuple) -> bool:
        """Whether `values` are what the export takes (its wrapper checks nothing itself)."""
        return len(values) == len(self.args) and all(check(v) for check, v in zip(self.args, values))


def _checker(spec: dict[str, Any]) -> Callable[[Any], bool]:
    """A test of one argument against its type in a manifest (`accel.native_build.type_spec`):
    an array of that dtype and dimension, C-contiguous and writeable; a named tuple whose fields
    pass theirs; a bool; an int; a number that is not a bool."""
    import numpy as np
    kind = spec["kind"]
    if kind == "array":
        dtype, ndim = np.dtype(spec["dtype"]), spec["ndim"]
        return lambda v: (isinstance(v, np.ndarray) and v.dtype == dtype and v.ndim == ndim
                          and v.flags.c_contiguous and v.flags.writeable)
    if kind == "record":
        fields = [_checker(field) for field in spec["fields"]]
        return lambda v: (isinstance(v, tuple) and hasattr(v, "_fields") and len(v) == len(fields)
                          and all(check(f) for check, f in zip(fields, v)))
    if kind == "bool":
        return lambda v: isinstance(v, (bool, np.bool_))
    numbers = (int, np.integer) if kind == "int" else (int, float, np.integer, np.floating)
    return lambda v: not isinstance(v, (bool, np.bool_)) and isinstance(v, numbers)


def source_digest(paths: list[str]) -> str:
    """SHA-256 over the named source files (paths relative to the project root), in order."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.encode())
        digest.update((ROOT / path).read_bytes())
    return digest.hexdigest()


def load_native(directory: Path) -> dict[str, NativeKernel]:
    """The ahead-of-time kernels built in `directory`, by kernel name; none when there is no
    build, or when any source it was built from has changed since (a stale build)."""
    try:
        manifest = json.loads((directory / MANIFEST).read_text())
        if not manifest["exports"] or source_digest(manifest["sources"]) != manifest["digest"]:
            return {}
        spec = importlib.util.spec_from_file_location(manifest["module"], directory / manifest["file"])
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (OSError, ValueError, KeyError, ImportError):
        return {}
    return {name: NativeKernel(getattr(module, e["export"]), e["args"])
            for name, e in manifest["exports"].items()}


_native: dict[str, NativeKernel] | None = None


def native_kernels() -> dict[str, NativeKernel]:
    """This process's ahead-of-time kernels (loaded once; none with AIRSHIP_GS_NATIVE=0)."""
    global _native
    if _native is None:
        with _lock:
            if _native is None:
                off = os.environ.get("AIRSHIP_GS_NATIVE", "1") == "0"
                _native = {} if off else load_native(NATIVE_DIR)
    return _native
