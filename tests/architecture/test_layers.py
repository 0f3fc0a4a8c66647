"""The packages depend one way (docs/architecture.md): accel <- sim, control <- telemetry <- flight
<- validation, server <- cli. No module imports a package of a later layer, nor a private name
(`_x`) of another module. Imports are read from the sources (every `import` and `from ... import`,
module level or inside a function), so a new module is checked as soon as it exists."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# Each package and the packages it may import (besides itself).
ALLOWED = {
    "accel": set(),
    "sim": {"accel"},
    "control": {"accel"},
    "telemetry": {"accel", "sim", "control"},
    "flight": {"accel", "sim", "control", "telemetry"},
    "validation": {"accel", "sim", "control", "telemetry", "flight"},
    "server": {"accel", "sim", "control", "telemetry", "flight"},
    "cli": {"accel", "sim", "control", "telemetry", "flight", "validation", "server"},
}


def imports(path: Path) -> list[tuple[int, str, list[str]]]:
    """(line, module, imported names) of every import in a source file, relative ones resolved."""
    package = path.relative_to(ROOT).with_suffix("").parts
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level] + ((base,) if base else ()))
            out.append((node.lineno, base, [alias.name for alias in node.names]))
    return out


def sources() -> list[Path]:
    return sorted(p for package in ALLOWED for p in (ROOT / package).rglob("*.py"))


def test_every_package_of_the_project_has_a_layer():
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"tests", "bench"}
    assert packages == set(ALLOWED)


@pytest.mark.parametrize("path", sources(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_imports_point_down_the_layers(path):
    own = path.relative_to(ROOT).parts[0]
    upward = [f"line {line}: {module}" for line, module, _ in imports(path)
              if module.split(".")[0] in ALLOWED and module.split(".")[0] not in ALLOWED[own] | {own}]
    assert not upward, f"{own} may import only {sorted(ALLOWED[own])}"


@pytest.mark.parametrize("path", sources(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_private_name_crosses_modules(path):
    module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    private = [f"line {line}: {name} from {source}" for line, source, names in imports(path)
               if source.split(".")[0] in ALLOWED and source != module
               for name in names if name.startswith("_") and not name.startswith("__")]
    assert not private


def test_the_check_sees_an_upward_import(tmp_path):
    """The parser finds an import inside a function, and a relative one."""
    probe = ROOT / "sim" / "_layer_probe.py"
    probe.write_text("def f():\n    from server.app import create_app\nfrom .plant import _x\n")
    try:
        found = imports(probe)
    finally:
        probe.unlink()
    assert (2, "server.app", ["create_app"]) in found and (3, "sim.plant", ["_x"]) in found


NUMBA_INTERNALS = ("_nrt", "compiler.Flags", "_customize_tm_features", "_toplevel_target_context")


@pytest.mark.parametrize("path", sources(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_numbas_private_internals_stay_in_one_module(path):
    """Only accel/numba_internals.py touches numba's private API, each use beside the figure it buys."""
    if path == ROOT / "accel" / "numba_internals.py":
        return
    text = path.read_text()
    assert not [name for name in NUMBA_INTERNALS if name in text]
