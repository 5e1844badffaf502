"""The benchmark scripts (``benchmarks/``, not run by the suite: they take minutes to hours) still fit the package:
every name they import from ``eecosim`` exists, so a rename in the package cannot leave a benchmark that fails only
when someone runs it for the numbers of an issue."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

BENCHMARKS = sorted((Path(__file__).resolve().parent.parent / "benchmarks").glob("*.py"))


def _imports(path: Path):
    """(line, module, name or None) of every absolute import of eecosim in the file, nested ones included."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and not node.level and (node.module or "").split(".")[0] == "eecosim":
            yield from ((node.lineno, node.module, a.name) for a in node.names)
        elif isinstance(node, ast.Import):
            yield from ((node.lineno, a.name, None) for a in node.names if a.name.split(".")[0] == "eecosim")


@pytest.mark.parametrize("path", BENCHMARKS, ids=[p.name for p in BENCHMARKS])
def test_every_eecosim_name_a_benchmark_imports_exists(path):
    missing = []
    for line, module, name in _imports(path):
        try:
            mod = importlib.import_module(module)
        except ImportError as e:
            missing.append(f"{path.name}:{line}: {module} ({e})")
            continue
        if name is not None and not hasattr(mod, name):
            try:
                importlib.import_module(f"{module}.{name}")
            except ImportError:
                missing.append(f"{path.name}:{line}: {module}.{name}")
    assert missing == []


def test_a_name_that_does_not_exist_is_found(tmp_path):
    p = tmp_path / "b.py"
    p.write_text("import os\n\ndef main():\n    from eecosim.paper.collision import run_system\n")
    assert list(_imports(p)) == [(4, "eecosim.paper.collision", "run_system")]
    assert not hasattr(importlib.import_module("eecosim.paper.collision"), "run_system")
