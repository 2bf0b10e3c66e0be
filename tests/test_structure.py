"""The stack the code really has, read from its source (AST), issue 15: no import
cycle even counting function-level imports, no import of another module's
``_private`` names, few function-level imports of project modules (lazy imports
of optional extras do not count), no process words ("issue N") in library code,
and one small base for every verdict."""

import ast
import itertools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("impedance", "criteria", "studies")
#: Most function-level imports of project modules the packages may hold (the command
#: line's lazy imports, which keep ``pvhosting --help`` light, are among them).
MAX_FUNCTION_LEVEL = {"impedance": 0, "criteria": 0, "studies": 9}


def _modules():
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(rel.parts)
            out[name[:-9] if name.endswith(".__init__") else name] = path
    return out


def _targets(module, node, is_pkg):
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = module.split(".") if is_pkg else module.split(".")[:-1]
            base = base[:len(base) - node.level + 1]
            name = ".".join(base + ([node.module] if node.module else []))
        else:
            name = node.module or ""
        return [(name, a.name) for a in node.names]
    return [(a.name, None) for a in node.names]


def _analyse():
    mods = _modules()
    edges = {m: set() for m in mods}
    private, local, words = [], {}, []
    for m, path in mods.items():
        src = path.read_text(encoding="utf-8")
        tree = ast.parse(src)
        for parent in ast.walk(tree):
            for child in ast.iter_child_nodes(parent):
                child.parent = parent
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            inner = False
            up = getattr(node, "parent", None)
            while up is not None:
                if isinstance(up, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    inner = True
                up = getattr(up, "parent", None)
            hit = False
            for target, name in _targets(m, node, is_pkg):
                cand = target if target in mods else (
                    f"{target}.{name}" if f"{target}.{name}" in mods else None)
                if not cand:
                    continue
                hit = True
                if cand != m and not (m.startswith(cand + ".") and cand in PACKAGES):
                    edges[m].add(cand)
                if name and name.startswith("_") and not name.startswith("__") and cand != m:
                    private.append(f"{m} <- {cand}.{name}")
            if hit and inner:
                local.setdefault(m.split(".")[0], []).append(f"{m}:{node.lineno}")
        for i, line in enumerate(src.splitlines(), 1):
            if re.search(r"\bissues? \d+\b|\bas before\b", line):
                words.append(f"{path.relative_to(ROOT)}:{i}")
    return mods, edges, private, local, words


def _cycles(edges):
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = itertools.count()

    def strong(v):
        index[v] = low[v] = next(counter)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            strong(v)
    return out


ANALYSIS = _analyse()


@pytest.mark.parametrize("package", ["criteria", "impedance", "studies"])
def test_no_import_cycle(package):
    _, edges, _, _, _ = ANALYSIS
    cycles = [c for c in _cycles(edges) if c[0].startswith(package + ".")]
    assert not cycles, cycles


@pytest.mark.parametrize("package", ["criteria", "impedance", "studies"])
def test_no_private_names_across_modules(package):
    """No module, in the package or outside it, imports the package's private names."""
    _, _, private, _, _ = ANALYSIS
    mine = [p for p in private if p.split(" <- ")[1].startswith(package + ".")]
    assert not mine, mine


@pytest.mark.parametrize("package, most", sorted(MAX_FUNCTION_LEVEL.items()))
def test_few_function_level_imports(package, most):
    _, _, _, local, _ = ANALYSIS
    assert len(local.get(package, [])) <= most, local.get(package)


def test_impedance_parameters_import_no_port_and_no_model():
    """The parameter modules are the bottom of impedance: they import one another only."""
    _, edges, _, _, _ = ANALYSIS
    bottom = {"impedance.errors", "impedance.checks", "impedance.pll", "impedance.gfm",
              "impedance.parameters"}
    for low in sorted(bottom):
        assert edges[low] <= bottom - {"impedance.parameters"}, (low, sorted(edges[low]))
    assert "impedance.parameters" in edges["impedance.ports"]     # the probe sees edges


def test_no_process_words_in_library_code():
    assert not ANALYSIS[4], ANALYSIS[4]


def test_every_verdict_has_the_one_base():
    from criteria.bandlimited import BandVerdict
    from criteria.dq import DQPoleVerdict, DQVerdict
    from criteria.generalized import GeneralizedVerdict
    from criteria.nyquist import NyquistVerdict
    from criteria.poles import PoleVerdict
    from criteria.results import Verdict
    from criteria.sampled import SampledVerdict
    import dataclasses
    for cls in (NyquistVerdict, BandVerdict, GeneralizedVerdict, PoleVerdict, SampledVerdict,
                DQVerdict, DQPoleVerdict):
        assert issubclass(cls, Verdict), cls
        names = {f.name for f in dataclasses.fields(cls)}
        assert {"stable", "decided", "method", "notes"} <= names, (cls, names)


def test_a_verdict_says_what_it_is():
    from criteria import is_stable
    from impedance import Grid, Inverter
    inv = Inverter.paper()
    assert is_stable([(inv, 10)], Grid(L=38e-6)).headline() == "stable (nyquist)"
    assert is_stable([(inv, 30)], Grid(L=38e-6)).headline() == "unstable (nyquist)"
