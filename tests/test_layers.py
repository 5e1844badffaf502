"""The folder tree is the architecture: no import cycles, and the engine knows nothing of the paper.

Every project module's imports are read with :mod:`ast` (module level and inside functions alike), resolved to
project modules, and checked:

* no cycle anywhere in the project's import graph;
* ``eecosim.engine`` imports nothing from ``eecosim.studies``, ``eecosim.paper``, ``eecosim.cli``,
  ``eecosim.models``, ``eecosim.fmus`` or matplotlib;
* ``eecosim.studies`` imports nothing from ``eecosim.paper``, ``eecosim.cli``, ``eecosim.models``,
  ``eecosim.fmus`` or matplotlib;
* ``eecosim.paper`` does not import the command line or the safety studies built on it;
* ``eecosim.safety`` does not import the command line (which hands it what it needs);
* the public API (``eecosim.api``) sits beside the command line: it imports neither the command line nor is it
  imported by the layers below it; the package's ``__init__`` names it only as a string (loaded lazily).
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# the repository's folders and the names they have in the one namespace (pyproject.toml's package-dir)
PACKAGES = {"harness": "eecosim", "models": "eecosim.models", "fmus": "eecosim.fmus"}

FORBIDDEN = {
    "eecosim.engine": ("eecosim.studies", "eecosim.paper", "eecosim.safety", "eecosim.cli", "eecosim.api",
                       "eecosim.models", "eecosim.fmus", "matplotlib"),
    "eecosim.studies": ("eecosim.paper", "eecosim.safety", "eecosim.cli", "eecosim.api", "eecosim.models",
                        "eecosim.fmus", "matplotlib"),
    "eecosim.paper": ("eecosim.cli", "eecosim.safety", "eecosim.api"),
    "eecosim.safety": ("eecosim.cli", "eecosim.api"),
    "eecosim.api": ("eecosim.cli",),
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([PACKAGES[parts[0]], *parts[1:]])


def project_modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            out[module_name(f)] = f
    return out


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """Every module ``name`` imports (absolute names; a ``from pkg import mod`` of a submodule names it)."""
    return set(_imports_of(name, str(path), path.read_text(), frozenset(known)))


@functools.lru_cache(maxsize=None)
def _imports_of(name: str, filename: str, text: str, known: frozenset) -> frozenset:
    """:func:`imports_of` of a source, worked out once for the tests of this file."""
    tree = ast.parse(text, filename)
    path = Path(filename)
    is_pkg = path.name == "__init__.py"
    here = name if is_pkg else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            for a in node.names:
                if f"{mod}.{a.name}" in known:
                    out.add(f"{mod}.{a.name}")
    return frozenset(out)


def graph() -> dict[str, set[str]]:
    mods = project_modules()
    known = set(mods)
    g = {}
    for name, path in mods.items():
        deps = set()
        for imp in imports_of(name, path, known):
            # an import of a.b.c depends on a.b.c (or the nearest project module above it)
            while imp and imp not in known and "." in imp:
                imp = imp.rpartition(".")[0]
            if imp in known and imp != name:
                deps.add(imp)
        g[name] = deps
    return g


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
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

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def _within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def test_only_the_one_namespace_is_imported():
    """Nothing imports the folders by their own names (harness, models, fmus): only eecosim.*, in the package, the
    tests, the benchmarks and the examples alike (two names for one module would be two modules)."""
    files = [*project_modules().values(), *(p for d in ("tests", "benchmarks", "examples") for p in (ROOT / d).rglob("*.py"))]
    bad = []
    for path in files:
        for imp in imports_of("x.y", path, set()):
            if imp.split(".")[0] in PACKAGES:
                bad.append(f"{path.relative_to(ROOT)} imports {imp}")
    assert bad == []


def test_no_import_cycles():
    # ``from pkg import mod`` counts as importing ``pkg`` too (its __init__ runs), as the project's import-cycle checker
    # counts it: a package that re-exports its modules is imported by its modules as ``import pkg.mod as mod``
    assert cycles(graph()) == []


def layer_violations() -> list[str]:
    mods = project_modules()
    known = set(mods)
    bad = []
    for name, path in mods.items():
        for layer, banned in FORBIDDEN.items():
            if not _within(name, layer):
                continue
            for imp in sorted(imports_of(name, path, known)):
                hit = next((b for b in banned if _within(imp, b)), None)
                if hit:
                    bad.append(f"{name} imports {imp}")
    return bad


def test_layers():
    assert layer_violations() == []


def test_the_checker_sees_a_cycle_and_a_layer_breach(tmp_path):
    """The checks above can fail: a made-up graph with a cycle is found, and the real tree is walked."""
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    mods = project_modules()
    assert "eecosim.engine.algorithm" in mods and "eecosim.paper.metrics" in mods
    # the paper's reproduce really is seen importing the engine (so the walk resolves imports)
    assert any(_within(d, "eecosim.engine") for d in graph()["eecosim.paper.reproduce"])


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_every_layer_has_modules(layer):
    assert any(_within(m, layer) for m in project_modules())
