"""Building the engine's C kernel (``kernel.c``, :mod:`eecosim.engine.kernel`) with the machine's C compiler.

Built as the native FMUs are (eecosim.fmus.native.build, which the engine may not import): C99, ``-O2``, no
floating-point contraction, never fast-math (:data:`CFLAGS`, the same flags; tests/harness/test_kernel.py holds
them equal), libm only. The library is named by a hash of its source, the flags and the compiler's version, in
``<cache>/kernel/`` (the set-up cache's parent folder, eecosim.engine.loader.cache; with the cache off a private
temporary folder removed at exit); one process builds at a time (``flock``) into a file renamed into place, so
processes share it safely. No C compiler: :func:`library` says why and the Python loop runs.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

from eecosim.engine.loader import cache
from eecosim.engine.privatedirs import private_dir

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "kernel.c"
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra", "-fvisibility=hidden")
_LOCK = threading.Lock()
_LIB: tuple | None = None        # (library or None, why not)
_PRIVATE_ROOT: str | None = None   # the private folder with the cache off (removed at exit)


def c_compiler() -> str | None:
    for cand in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        if shutil.which(cand.split()[0]):
            return cand
    return None


def _version(cc: str) -> str:
    """The compiler as a cache key: its command and the resolved file's size and modification time (a stat, not
    a ``--version`` process per run: a compiler upgraded in place has a new file)."""
    exe = shutil.which(cc.split()[0])
    try:
        st = os.stat(os.path.realpath(exe)) if exe else None
    except OSError:
        st = None
    return f"{cc} {os.path.realpath(exe) if exe else '?'} {st.st_size if st else '?'} {st.st_mtime_ns if st else '?'}"


def _folder() -> Path:
    top = cache.root()
    if top is not None:
        return top.parent / "kernel"
    global _PRIVATE_ROOT
    if _PRIVATE_ROOT is None:
        _PRIVATE_ROOT = private_dir("eecosim-kernel-")
    return Path(_PRIVATE_ROOT)


def build(folder: Path | None = None) -> Path:
    """The kernel's shared library, compiled if missing; RuntimeError naming the command when compiling fails."""
    cc = c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found ($CC, cc, gcc, clang)")
    src = SOURCE.read_bytes()
    ext = ".dll" if sys.platform == "win32" else ".so"
    key = hashlib.sha256(src + "\0".join(CFLAGS).encode() + _version(cc).encode()).hexdigest()[:20]
    folder = folder or _folder()
    lib = folder / f"eecosim_kernel_{key}{ext}"
    if lib.is_file():
        return lib
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    import fcntl

    with open(folder / ".build.lock", "a+") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        if lib.is_file():
            return lib
        part = folder / f".{lib.name}.{os.getpid()}.part"
        cmd = cc.split() + list(CFLAGS) + ["-fPIC", "-shared", "-o", str(part), str(SOURCE), "-lm"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode:
            part.unlink(missing_ok=True)
            raise RuntimeError(f"compiling the kernel failed: {' '.join(cmd)}\n{p.stderr.strip()}")
        os.replace(part, lib)
    return lib


def library():
    """(the loaded kernel library, None) or (None, why it is not available); built and loaded once per process."""
    global _LIB
    with _LOCK:
        if _LIB is None:
            try:
                lib = ctypes.CDLL(str(build()))
                lib.ek_run_steps.restype = ctypes.c_int64
                _LIB = (lib, None)
            except (OSError, RuntimeError) as exc:
                _LIB = (None, f"the compiled kernel is not available: {exc}")
        return _LIB
