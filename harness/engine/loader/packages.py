"""The Python packages PythonFMU FMUs carry: one version of a module name per process, and a lint of the slave class."""

from __future__ import annotations

import ast
import functools
import hashlib
import platform as _host
import re
import sys
import threading
import zipfile
from pathlib import Path

from eecosim.engine.errors import FmuLoadError

_PACKAGES_LOCK = threading.Lock()

_PACKAGES: dict[str, tuple[str, str]] = {}    # top-level module name -> (sha256 of its files, FMU path)


def python_packages(unzipdir: str | Path) -> dict[str, str]:
    """The importable top-level modules/packages a PythonFMU FMU carries in ``resources/`` -> sha256 of their
    files, the entry module (``slavemodule.txt``) included: PythonFMU imports it by name, so a second FMU whose
    entry module has the same name gets the first one's class. The embedded ``pythonfmu`` copy is left out (the
    host's is used either way). Empty for FMUs that are not PythonFMU's."""
    res = Path(unzipdir) / "resources"
    if not (res / "slavemodule.txt").is_file():
        return {}
    skip = {"pythonfmu"}
    out = {}
    for p in sorted(res.iterdir()):
        if p.is_dir() and (p / "__init__.py").is_file() and p.name not in skip:
            out[p.name] = _folder_digest(p)
        elif p.is_file() and p.suffix == ".py" and p.stem not in skip:
            out[p.stem] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def claim_python_packages(path: str | Path, packages: dict[str, str]) -> None:
    """Record that the FMU at ``path`` will import ``packages`` (name -> sha256) into this process; FmuLoadError
    naming both hashes if another FMU loaded in this process (instantiated or not yet) uses a different module of
    the same name, or the host itself imported a module of that name: PythonFMU would give this FMU that code
    instead (it imports by name into the shared ``sys.modules``), a silent mix of code versions."""
    with _PACKAGES_LOCK:
        for name, digest in packages.items():
            problem = _package_conflict(path, name, digest)
            if problem:
                raise FmuLoadError(problem)
        for name, digest in packages.items():
            _PACKAGES.setdefault(name, (digest, str(path)))


def _folder_digest(folder: Path) -> str:
    """sha256 over a package folder's files (relative '/' paths in sorted order, then content; no __pycache__)."""
    files = sorted((f.relative_to(folder).as_posix(), f) for f in folder.rglob("*")
                   if f.is_file() and "__pycache__" not in f.relative_to(folder).parts)
    h = hashlib.sha256()
    for rel, f in files:
        h.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _module_digest(module) -> str | None:
    """sha256 of an imported module's file, or of its package folder (as :func:`python_packages` computes it)."""
    f = getattr(module, "__file__", None)
    try:
        if not f:
            return None
        p = Path(f)
        if p.name != "__init__.py":
            return hashlib.sha256(p.read_bytes()).hexdigest()
        if not p.is_file():
            return None
        return _folder_digest(p.parent)
    except OSError:
        return None


_CONTENT_NAMED = re.compile(r"_[0-9a-f]{12}$")   # module names that carry their source hash (fmus/build.py)


def _package_conflict(path, name: str, digest: str) -> str:
    """Why the FMU at ``path`` cannot import its module ``name`` (sha256 ``digest``) here ('' if it can)."""
    prev = _PACKAGES.get(name)
    if prev is None:
        if name not in sys.modules:
            return ""                # not imported yet
        have = _module_digest(sys.modules[name])
        if have == digest:
            return ""                # the host imported the very same code
        if have is None and _CONTENT_NAMED.search(name):
            # its file is gone (another in-process host, e.g. libcosim, extracted the FMU and removed the folder);
            # fmus/build.py names modules after their source hash, so the same name is the same code
            return ""
        where = getattr(sys.modules[name], "__file__", None) or "?"
        return (f"{path}: its Python module {name!r} (sha256 {digest[:12]}) would be shadowed by the module "
                f"{name!r} this process already imported from {where}; PythonFMU shares sys.modules with the "
                f"host, so the FMU would silently run that code. Load it in a separate process or rename the "
                f"module")
    if prev[0] != digest:
        return (f"{path}: its Python module {name!r} (sha256 {digest[:12]}) differs from the module of the same "
                f"name that {prev[1]} (sha256 {prev[0][:12]}) brought into this process; PythonFMU imports by "
                f"name into the shared sys.modules, so this FMU would silently run the other's code. Load it in a "
                f"separate process, or rebuild the FMUs so the names differ (fmus/build.py names its bundle "
                f"after the source hash)")
    return ""


def _zip_python_packages(zf: zipfile.ZipFile, names: list[str], slave_module: str | None) -> dict[str, str]:
    """:func:`python_packages` from the zip (same digests as from the extracted folder)."""
    skip = {"pythonfmu"}
    groups: dict[str, list[str]] = {}
    singles: dict[str, str] = {}
    for n in sorted(names):
        if not n.startswith("resources/") or n.endswith("/") or "__pycache__" in n.split("/"):
            continue
        rest = n[len("resources/"):]
        top, _, sub = rest.partition("/")
        if sub:
            groups.setdefault(top, []).append(n)
        elif top.endswith(".py"):
            singles[top[:-3]] = n
    out = {}
    for top, members in groups.items():
        if top in skip or f"resources/{top}/__init__.py" not in members:
            continue
        h = hashlib.sha256()
        for n in sorted(members, key=lambda m: m[len(f"resources/{top}/"):]):
            h.update(n[len(f"resources/{top}/"):].encode() + b"\0" + zf.read(n) + b"\0")
        out[top] = h.hexdigest()
    for stem, n in singles.items():
        if stem not in skip:
            out[stem] = hashlib.sha256(zf.read(n)).hexdigest()
    return dict(sorted(out.items()))


def _check_packages(path, packages: dict[str, str]) -> None:
    """The checks of :func:`claim_python_packages`, recording nothing (preflight loads nothing)."""
    with _PACKAGES_LOCK:
        for name, digest in packages.items():
            problem = _package_conflict(path, name, digest)
            if problem:
                raise FmuLoadError(problem)


def _falls_through(body: list) -> bool:
    """Whether execution can reach the end of the statement list ``body`` (conservative: True when unsure)."""
    if not body:
        return True
    last = body[-1]
    if isinstance(last, (ast.Return, ast.Raise)):
        return False
    if isinstance(last, ast.If):
        return _falls_through(last.body) or _falls_through(last.orelse)
    if isinstance(last, ast.Try) or type(last).__name__ == "TryStar":
        if last.finalbody and not _falls_through(last.finalbody):
            return False
        main = _falls_through(last.body) and (not last.orelse or _falls_through(last.orelse))
        return main or any(_falls_through(h.body) for h in last.handlers)
    if isinstance(last, ast.With):
        return _falls_through(last.body)
    if isinstance(last, ast.While) and isinstance(last.test, ast.Constant) and last.test.value is True:
        return any(isinstance(n, ast.Break) for n in ast.walk(last))
    return True


def _lint_pythonfmu(zf: zipfile.ZipFile, names: list[str]) -> list[str]:
    """Warnings about ``do_step`` methods that may return None: PythonFMU treats a falsy return as 'terminate'
    (fmi2Discard, wantsToTerminate), not as success."""
    out = []
    for n in sorted(names):
        if not (n.startswith("resources/") and n.endswith(".py")) or n.startswith("resources/pythonfmu/"):
            continue
        out += _lint_module(n, zf.read(n))
    return out


@functools.lru_cache(maxsize=256)
def _lint_module(n: str, source: bytes) -> tuple[str, ...]:
    """:func:`_lint_pythonfmu`'s warnings about the bundled module ``n`` with this ``source``: the same file in
    several FMUs, and in every preflight of a process, is parsed once."""
    try:
        tree = ast.parse(source, filename=n)
    except (SyntaxError, ValueError) as exc:
        return (f"{n}: cannot be parsed by this Python ({_host.python_version()}): {exc}",)
    out = []
    for cls in (c for c in ast.walk(tree) if isinstance(c, ast.ClassDef)):
        for fn in cls.body:
            if not (isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)) and fn.name == "do_step"):
                continue
            where = f"{n} line {fn.lineno}: {cls.name}.do_step"
            bare = [r.lineno for r in ast.walk(fn) if isinstance(r, ast.Return) and (
                r.value is None or (isinstance(r.value, ast.Constant) and r.value.value is None))]
            if bare:
                out.append(f"{where} returns None (line {', '.join(map(str, bare))}); PythonFMU treats that "
                           f"as 'terminate the simulation' - did you forget `return True`?")
            if _falls_through(fn.body):
                out.append(f"{where} can end without a return statement (returns None: PythonFMU treats "
                           f"that as 'terminate the simulation') - did you forget `return True`?")
    return tuple(out)
