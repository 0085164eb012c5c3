"""The package's layers: imports run downward only, and no two modules import each other.

The layers, lowest first (each subpackage's ``__init__`` says what it owns and what it
may import; docs/architecture.md draws the picture):

    errors, lazy, _version < planning < maps < sim < control < estimation < disturbances < mission
           < outputs < campaigns < envs < cli

A module may import its own layer and the layers below it, never one above; the
package's own ``__init__`` (the public API, re-exported lazily) and ``__main__``
stand above every layer. Imports inside functions count too: a lazy import is still
a dependency. The check reads the source with ``ast``, so it needs no import of the
package and names the file and line of every violation.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "quadbug_mj"
LAYERS = (("errors", "lazy", "_version"), "planning", "maps", "sim", "control", "estimation", "disturbances",
          "mission", "outputs", "campaigns", "envs", "cli")
FACADE = ("quadbug_mj", "quadbug_mj.__main__")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, absolute dotted name) of every quadbug_mj import in the file, in any scope."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("quadbug_mj"):
                continue
            for alias in node.names:  # 'from pkg import submodule' depends on the submodule
                sub = f"{target}.{alias.name}"
                out.append((node.lineno, sub if _is_module(sub) else target))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("quadbug_mj")]
    return out


def _is_module(dotted: str) -> bool:
    rel = Path(*dotted.split(".")[1:])
    return (PACKAGE_DIR / rel).with_suffix(".py").is_file() or (PACKAGE_DIR / rel / "__init__.py").is_file()


def layer_of(dotted: str) -> int:
    parts = dotted.split(".")
    if len(parts) < 2:
        raise AssertionError(f"{dotted} is the facade, which no layer may import")
    for i, layer in enumerate(LAYERS):
        if parts[1] in ((layer,) if isinstance(layer, str) else layer):
            return i
    raise AssertionError(f"{dotted} belongs to no layer: add it to LAYERS here and to docs/architecture.md")


SOURCES = sorted(PACKAGE_DIR.rglob("*.py"))


def test_every_module_belongs_to_a_layer():
    for path in SOURCES:
        name = module_name(path)
        if name not in FACADE:
            layer_of(name)


def test_imports_run_downward_only():
    violations = []
    for path in SOURCES:
        name = module_name(path)
        if name in FACADE:
            continue
        for line, target in imported_modules(path):
            if target in FACADE or layer_of(target) > layer_of(name):
                violations.append(f"{path.relative_to(PACKAGE_DIR.parent)}:{line}: {name} imports {target}")
    assert not violations, "upward imports:\n" + "\n".join(violations)


def test_no_two_modules_import_each_other():
    graph = {module_name(p): {t for _, t in imported_modules(p)} for p in SOURCES}
    pairs = sorted({tuple(sorted((a, b))) for a, deps in graph.items() for b in deps
                    if b != a and a in graph.get(b, ())
                    # a package's __init__ re-exporting its own submodules is its interface
                    and not (b.startswith(a + ".") or a.startswith(b + "."))})
    assert not pairs, f"modules that import each other: {pairs}"


def _planted(tmp_path: Path, source: str) -> Path:
    """A copy of the package's layout with one extra module, for the tests of the test."""
    root = tmp_path / "quadbug_mj"
    for sub in LAYERS[1:]:  # the subpackages
        (root / sub).mkdir(parents=True)
        (root / sub / "__init__.py").write_text("")
    (root / "__init__.py").write_text("")
    (root / "errors.py").write_text("")
    (root / "planning" / "planted.py").write_text(source)
    return root


@pytest.mark.parametrize("source, upward", [
    ("from quadbug_mj.sim import world\n", True),
    ("def f():\n    from ..mission import flight\n", True),  # lazy and relative: still upward
    ("from quadbug_mj.errors import MapError\n", False),
    ("from . import scan\n", False),
])
def test_the_check_sees_an_upward_import(tmp_path, monkeypatch, source, upward):
    root = _planted(tmp_path, source)
    monkeypatch.setattr(__import__(__name__), "PACKAGE_DIR", root)
    path = root / "planning" / "planted.py"
    found = [t for _, t in imported_modules(path) if layer_of(t) > layer_of(module_name(path))]
    assert bool(found) == upward, found
