"""Shared helpers of the benchmark scripts: import path, machine description, timing, Markdown tables.

Every script puts the repository root first on ``sys.path`` (the source tree can be switched with the
environment variable ``EECOSIM_SRC``, e.g. an exported older commit, to measure "before" figures with the same
script), prints one Markdown section, and exposes ``section(quick=False) -> str`` for ``run_all.py``.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = Path(os.environ.get("EECOSIM_SRC", ROOT)).resolve()
if str(SRC) not in sys.path:
    sys.path.insert(0, str(SRC))

PACKAGES = ("fmpy", "pythonfmu", "libcosimpy", "ecospy", "numpy", "scipy", "pandas", "dask", "distributed")
LOADED = 0.5     # load average (1 min) above which a table is marked "measured under load"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def versions() -> dict[str, str | None]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def load() -> float:
    return os.getloadavg()[0]


def machine() -> str:
    """One Markdown paragraph: CPU, cores, Python, package versions, load now."""
    v = ", ".join(f"{k} {x}" for k, x in versions().items() if x)
    return (f"CPU {cpu_model()}, {os.cpu_count()} cores, Linux {platform.release()}, Python "
            f"{platform.python_version()}; {v}. Load average (1/5/15 min) at start: "
            f"{'/'.join(f'{x:.2f}' for x in os.getloadavg())}.")


def load_note(load_start: float) -> str:
    """The caveat every table carries: the load average at its start and end."""
    l1 = load()
    tag = "**measured under load**" if max(load_start, l1) > LOADED else "measured on an idle machine"
    return f"_{tag} (load average {load_start:.2f} at start, {l1:.2f} at end, {os.cpu_count()} cores)_"


def median_time(fn, repeat: int = 3) -> tuple[float, list[float]]:
    """Median wall time [s] of ``repeat`` calls of ``fn()`` and all of them."""
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts


def table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def fmt(x: float, digits: int = 3) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}g}"
