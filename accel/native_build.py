"""Kernels compiled ahead of time (numba.pycc) into one extension module with a manifest: its
exports, their argument types and the digest of every source file they were compiled from (a
stale build is never used: see `accel.jit.load_native`). The module is built for this machine's
CPU; its exports release the GIL (as `nogil=True` kernels do), so Monte Carlo flies its groups
of airships in threads. Where nothing can be built (a numba without pycc, no C compiler) the
manifest lists no exports, and numba's JIT runs everything. `flight.native` names the kernels.
"""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

from accel.jit import MANIFEST, ROOT, Kernel, load_native, numba, source_digest
from accel.numba_internals import releasing_the_gil

MODULE = "airship_gs_native"
A1, A2 = "f8[::1]", "f8[:,::1]"  # the signature types of a vector and a C-ordered matrix


def argument_spec(signature: Any) -> list[dict]:
    """The argument types of a numba signature (a string or a numba Signature), as
    `accel.jit.NativeKernel` checks them."""
    return [type_spec(arg) for arg in numba().core.sigutils.normalize_signature(signature)[0]]


def type_spec(arg: Any) -> dict:
    """One argument type: an array (dtype, ndim), a record (a named tuple: its fields' types),
    a bool, an int or a float."""
    types = numba().core.types
    if isinstance(arg, types.Array):
        return {"kind": "array", "dtype": str(arg.dtype), "ndim": arg.ndim}
    if isinstance(arg, types.BaseNamedTuple):
        return {"kind": "record", "fields": [type_spec(field) for field in arg.types]}
    if isinstance(arg, types.Boolean):
        return {"kind": "bool"}
    return {"kind": "int" if isinstance(arg, types.Integer) else "float"}


def export_name(kernel: Kernel) -> str:
    return kernel.name.replace(".", "__")


def project_sources() -> list[str]:
    """The project's source files imported so far (what the exports were compiled from)."""
    files = set()
    for module in list(sys.modules.values()):
        path = Path(getattr(module, "__file__", None) or "/").resolve()
        if path.suffix == ".py" and path.is_relative_to(ROOT) and ".venv" not in path.parts:
            files.add(path.relative_to(ROOT).as_posix())
    return sorted(files)


def build(table: dict[Kernel, str], directory: Path) -> dict:
    """Compile `table`'s kernels (kernel -> signature) into `directory` and write its manifest;
    returns the manifest."""
    manifest = {"module": MODULE, "file": "", "numba": numba().__version__, "exports": {},
                "sources": project_sources()}
    manifest["digest"] = source_digest(manifest["sources"])
    directory.mkdir(parents=True, exist_ok=True)
    for old in directory.glob(f"{MODULE}*"):
        old.unlink()
    try:
        manifest["file"] = compile_module(table, directory)
    except Exception as exc:  # no pycc in this numba, no C compiler, ...: numba's JIT does it all
        print(f"native_build: nothing built ahead of time ({type(exc).__name__}: {exc}); "
              "simulate will use numba's JIT", file=sys.stderr)
    else:
        manifest["exports"] = {k.name: {"export": export_name(k), "args": argument_spec(s)}
                               for k, s in table.items()}
    (directory / MANIFEST).write_text(json.dumps(manifest, indent=1))
    return manifest


def compile_module(table: dict[Kernel, str], directory: Path) -> str:
    """Compile `table`'s kernels into one extension module in `directory`; its file name."""
    from numba.pycc import CC, compiler
    with tempfile.TemporaryDirectory() as tmp, releasing_the_gil(compiler):
        cc = CC(MODULE)
        cc.output_dir, cc.target_cpu, cc.verbose = tmp, "host", False
        for kernel, signature in table.items():
            cc.export(export_name(kernel), signature)(kernel.py_func)
        cc.compile()
        built = next(Path(tmp).glob(f"{MODULE}*"))
        shutil.copy(built, directory / built.name)
    return built.name


def clear_jit_cache() -> None:
    """Delete numba's JIT cache of the project's sources: it is kept per file and does not notice
    a changed callee in another file."""
    for path in ROOT.rglob("*.nb[ic]"):
        if ".venv" not in path.parts and "node_modules" not in path.parts:
            path.unlink()


def is_current(directory: Path) -> bool:
    """Whether `directory` holds a build of today's sources by this numba (nothing to rebuild:
    `make` runs this after any source change, most of which do not touch the kernels)."""
    try:
        manifest = json.loads((directory / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return manifest.get("numba") == importlib.metadata.version("numba") and bool(load_native(directory))
