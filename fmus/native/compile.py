"""Compile the native physics + stepping sources (``fmus/native/src/physics``) into a shared library for tests
and benchmarks (loaded with ctypes, see :mod:`eecosim.fmus.native.physics_ctypes`).

The flags keep the C arithmetic identical to CPython's: C99, no FMA contraction (``-ffp-contract=off``), no
fast-math reassociation; libm only. Build products go to ``out_dir`` (use a git-ignored folder such as
``fmus/build/``); nothing is committed.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

SRC_DIR = Path(__file__).resolve().parent / "src" / "physics"
SOURCES = ("eecosim_physics.c", "eecosim_stepping.c", "eecosim_interface.c", "eecosim_arm.c")
HEADERS = ("eecosim_physics.h", "eecosim_stepping.h", "eecosim_interface.h", "eecosim_arm.h")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra",
          "-Werror")
LIBS = ("-lm",)
DEFAULT_OUT_DIR = Path(__file__).resolve().parents[1] / "build" / "native-physics"


class CompilerNotFound(RuntimeError):
    """No C compiler: set $CC or install one (e.g. ``apt-get install gcc``)."""


class CompileError(RuntimeError):
    """The compiler refused the sources; the message carries its output."""


def _compiler() -> list[str]:
    cc = os.environ.get("CC") or "cc"
    argv = shlex.split(cc)
    if not argv or shutil.which(argv[0]) is None:
        raise CompilerNotFound(
            f"no C compiler found: {'$CC=' + repr(cc) if os.environ.get('CC') else 'cc'} is not on PATH; "
            "set CC to a C99 compiler or install one (e.g. apt-get install gcc)")
    return argv


def _suffix() -> str:
    if sys.platform == "darwin":
        return ".dylib"
    if sys.platform.startswith("win"):
        return ".dll"
    return ".so"


def build_physics_library(out_dir: os.PathLike | str | None = None) -> Path:
    """Compile the physics and stepping sources into a shared library in ``out_dir`` and return its path.

    The file name carries a hash of the sources, headers, compiler and flags, so an up-to-date library is reused
    and a changed source is rebuilt. Raises :class:`CompilerNotFound` without a compiler and
    :class:`CompileError` (with the compiler's output) if compilation fails.
    """
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT_DIR
    out.mkdir(parents=True, exist_ok=True)
    cc = _compiler()
    h = hashlib.sha256()
    for name in SOURCES + HEADERS:
        h.update(name.encode())
        h.update((SRC_DIR / name).read_bytes())
    h.update(" ".join(cc + list(CFLAGS) + list(LIBS)).encode())
    lib = out / f"libeecosim_physics-{h.hexdigest()[:12]}{_suffix()}"
    if lib.exists():
        return lib
    tmp = lib.with_name(lib.name + f".tmp{os.getpid()}")
    argv = cc + list(CFLAGS) + [str(SRC_DIR / s) for s in SOURCES] + ["-o", str(tmp)] + list(LIBS)
    try:
        proc = subprocess.run(argv, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerNotFound(f"cannot run the C compiler {cc[0]!r}: {exc}") from exc
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise CompileError(f"compiling the native physics failed ({' '.join(argv)}):\n{proc.stdout}{proc.stderr}")
    os.replace(tmp, lib)
    return lib


def build_program(main_source: str, name: str, out_dir: os.PathLike | str | None = None,
                  extra_flags: tuple[str, ...] = ("-O2",)) -> Path:
    """Compile a C program (``main_source``: its text, which includes ``eecosim_stepping.h``) together with the
    physics sources into an executable ``out_dir/name-<hash>`` (for benchmarks); reused while up to date."""
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT_DIR
    out.mkdir(parents=True, exist_ok=True)
    cc = _compiler()
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-O2")] + list(extra_flags)
    h = hashlib.sha256(main_source.encode())
    for src in SOURCES + HEADERS:
        h.update((SRC_DIR / src).read_bytes())
    h.update(" ".join(cc + flags).encode())
    exe = out / f"{name}-{h.hexdigest()[:12]}"
    if exe.exists():
        return exe
    main_c = out / f"{name}-{h.hexdigest()[:12]}.c"
    main_c.write_text(main_source)
    argv = cc + flags + ["-I", str(SRC_DIR), str(main_c)] + [str(SRC_DIR / s) for s in SOURCES] + \
        ["-o", str(exe)] + list(LIBS)
    proc = subprocess.run(argv, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CompileError(f"compiling {name} failed ({' '.join(argv)}):\n{proc.stdout}{proc.stderr}")
    return exe


if __name__ == "__main__":  # pragma: no cover
    print(build_physics_library(sys.argv[1] if len(sys.argv) > 1 else None))
