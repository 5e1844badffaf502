"""One BLAS thread while the master's small linear algebra runs (the identification's fits and matrix
exponentials, :mod:`eecosim.engine.identify`).

Its matrices are 2x2 to 8x8: a BLAS thread pool gains nothing on them, and when its threads contend for cores
shared with the FMUs and other work they cost 10 to 20 times the single-threaded time (measured on 2 shared cores:
a 1.45 s fig5 run 2.8 s against 0.47 s). :func:`one_thread` sets every OpenBLAS loaded in the process (numpy's and
scipy's own copies) to one thread and gives each its count back on exit; one thread or several, a BLAS call on
these sizes computes the same numbers (nothing is split between threads below OpenBLAS's size thresholds).

threadpoolctl does this for every BLAS and OpenMP runtime, but is not among the project's dependencies; this is
the part of it the master needs, with nothing but ctypes: the OpenBLAS libraries are the mapped files of the
process (``/proc/self/maps``) whose name holds ``openblas``, and their ``*openblas_set_num_threads*`` /
``*openblas_get_num_threads*`` functions (the names of OpenBLAS's plain, 64-bit-integer and scipy-openblas
builds). Where that finds nothing -- another BLAS (MKL, Accelerate), another OS without ``/proc`` -- it does
nothing: set ``OPENBLAS_NUM_THREADS``/``OMP_NUM_THREADS``/``MKL_NUM_THREADS`` = 1 in the environment there.
"""

from __future__ import annotations

import ctypes
import sys
from contextlib import contextmanager

# (get, set) function names of OpenBLAS's builds: plain, 64-bit integers, scipy-openblas 32 and 64
NAMES = (("openblas_get_num_threads", "openblas_set_num_threads"),
         ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
         ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
         ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"))

_found: dict[str, tuple] = {}     # library path -> (get, set), the libraries seen so far
_loaded: list[tuple] = []         # (get, set) of the OpenBLAS libraries of the last scan
_scanned_at = -1                  # len(sys.modules) at the last scan: numpy's and scipy's OpenBLAS are loaded
#                                   by an import (of their extension modules), so the process is scanned again
#                                   only after one (a scan reads /proc/self/maps: 1.7 ms for 640 mappings)


def _mapped_openblas() -> list[str]:
    try:
        with open("/proc/self/maps") as f:
            paths = {line.split(None, 5)[5].strip() for line in f if len(line.split(None, 5)) == 6}
    except OSError:
        return []
    return sorted(p for p in paths if "openblas" in p.rsplit("/", 1)[-1].lower())


def libraries() -> list[tuple]:
    """(get, set) of every OpenBLAS loaded in the process now (their ctypes functions)."""
    global _scanned_at, _loaded
    if len(sys.modules) != _scanned_at:
        paths = _mapped_openblas()
        for p in paths:
            if p in _found:
                continue
            try:
                lib = ctypes.CDLL(p)
            except OSError:
                _found[p] = ()
                continue
            for get, set_ in NAMES:
                g, s = getattr(lib, get, None), getattr(lib, set_, None)
                if g is not None and s is not None:
                    g.restype, g.argtypes, s.restype, s.argtypes = ctypes.c_int, [], None, [ctypes.c_int]
                    _found[p] = (g, s)
                    break
            else:
                _found[p] = ()
        _loaded, _scanned_at = [_found[p] for p in paths if _found[p]], len(sys.modules)
    return _loaded


def thread_counts() -> list[int]:
    """The thread count of every OpenBLAS loaded (empty: none found)."""
    return [g() for g, _ in libraries()]


@contextmanager
def one_thread():
    """Every OpenBLAS loaded in the process at one thread inside, its own count again on exit."""
    changed = []
    for g, s in libraries():
        n = g()
        if n != 1:
            s(1)
            changed.append((s, n))
    try:
        yield
    finally:
        for s, n in changed:
            s(n)
