"""impedance as a stack (issue 15), read from the source (AST), so that the figures stay true:
no import cycle among its modules, imports inside functions counted; no module of the
toolkit imports an impedance module's private (``_name``) names; and no impedance function
imports a project module (an optional or heavy extra such as scipy, xarray or
python-control may still be imported where it is used)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("impedance", "criteria", "studies")


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, source: str, is_package: bool = False) -> list[tuple[str, str | None, bool]]:
    """``(module, imported name or None, inside a function)`` for every import of a
    project module in the source of module ``name``; ``from . import x`` of a submodule
    ``x`` gives ``(x, None)``."""
    package = name if is_package else name.rpartition(".")[0]
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                      ast.Lambda))
            if isinstance(child, ast.Import):
                found.extend((a.name, None, inner) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    parts = package.split(".")
                    base = parts[:len(parts) - child.level + 1]
                    module = ".".join(base + ([child.module] if child.module else []))
                else:
                    module = child.module or ""
                for a in child.names:
                    sub = f"{module}.{a.name}"
                    found.append((sub, None, inner) if sub in MODULES else (module, a.name, inner))
            visit(child, inner)

    visit(ast.parse(source), False)
    return [(m, n, inner) for m, n, inner in found if m in MODULES]


IMPORTS = {name: _imports(name, path.read_text(encoding="utf-8"), path.name == "__init__.py")
           for name, path in MODULES.items()}


def test_the_probe_sees_relative_private_and_function_level_imports():
    source = ("import numpy\nfrom .parameters import Grid, _hidden\nfrom . import sampled\n"
              "def f():\n    from .ports import Port\n")
    assert _imports("impedance.x", source) == [
        ("impedance.parameters", "Grid", False), ("impedance.parameters", "_hidden", False),
        ("impedance.sampled", None, False), ("impedance.ports", "Port", True)]
    assert _imports("impedance.timedomain", "from .circuit import propagate", True) == [
        ("impedance.timedomain.circuit", "propagate", False)]
    assert _imports("impedance.timedomain.y", "from ..checks import check_range") == [
        ("impedance.checks", "check_range", False)]


def _cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``edges`` as a path, or None."""
    state, stack = {}, []

    def walk(v):
        state[v] = "open"
        stack.append(v)
        for w in sorted(edges[v]):
            if state.get(w) == "open":
                return stack[stack.index(w):] + [w]
            if w not in state and (found := walk(w)):
                return found
        state[v] = "done"
        stack.pop()
        return None

    for v in sorted(edges):
        if v not in state and (found := walk(v)):
            return found
    return None


def test_impedance_has_no_import_cycle():
    inside = [m for m in MODULES if m.split(".")[0] == "impedance"]
    edges = {m: {t for t, _, _ in IMPORTS[m] if t in inside and t != m} for m in inside}
    assert edges["impedance.ports"] >= {"impedance.parameters", "impedance.norton_model"}
    assert _cycle(edges) is None, " -> ".join(_cycle(edges))


def test_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]


@pytest.mark.parametrize("importer", sorted(MODULES))
def test_no_private_name_of_impedance_is_imported(importer):
    reached = [f"{m}.{n}" for m, n, _ in IMPORTS[importer]
               if n and n.startswith("_") and not n.startswith("__")
               and m.split(".")[0] == "impedance" and m != importer]
    assert not reached, f"{importer} imports private names {reached}"


def test_no_impedance_function_imports_a_project_module():
    local = [f"{m} imports {t} inside a function" for m in MODULES if m.split(".")[0] == "impedance"
             for t, _, inner in IMPORTS[m] if inner]
    assert not local, local


def test_parameters_import_no_port_and_no_model():
    bottom = ("impedance.errors", "impedance.checks", "impedance.pll", "impedance.gfm",
              "impedance.parameters")
    for low in bottom:
        targets = {t for t, _, _ in IMPORTS[low]}
        assert targets <= set(bottom) - {"impedance.parameters"}, (low, targets)
