"""The wheel carries every subpackage (found by discovery, not listed by hand) and the files the code reads."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_wheel_holds_every_module_and_data_file(tmp_path):
    src = tmp_path / "src"   # a copy, so the build leaves nothing in the work tree
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for pkg in ("harness", "models", "fmus"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("build", "__pycache__", "*.fmu"))
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
                        "-w", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (wheel,) = tmp_path.glob("eecosim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {p.relative_to(ROOT).as_posix() for pkg in ("harness", "models", "fmus")
               for p in (ROOT / pkg).rglob("*.py")}
    assert modules - names == set()
    data = {p.relative_to(ROOT).as_posix() for p in [*(ROOT / "harness" / "systems").glob("*.toml"),
                                                     *(ROOT / "fmus" / "native" / "src").rglob("*.[ch]")]}
    assert len(data) > 10 and data - names == set()
    assert "harness/engine/slaves/fmi3.py" in names and "fmus/native/src/fmi/fmi3.c" in names
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "[eecosim.builtin_fmus]" in text and "fmus.builtin:builtin_fmus" in text and "[eecosim.tasks]" in text
