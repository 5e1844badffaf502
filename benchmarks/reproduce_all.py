"""Wall time of `eecosim reproduce all` at the resolution of results/ (11 V_c x 4 values per map), per item.

    python benchmarks/reproduce_all.py [--workers N] [--out DIR]

Runs into a fresh temporary folder (no resumed sweep points) unless --out is given, and prints a Markdown table:
each scenario's reference and co-simulation, each grid's reference and co-simulation sweep, and the total. Not a
test; the issue's aim is under 5 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile

from harness.reproduce import reproduce


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    out = a.out or tempfile.mkdtemp(prefix="eecosim-reproduce-")
    ctx = reproduce(["all"], out_root=out, workers=a.workers)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average before/after: {os.getloadavg()[0]:.1f}")
    print("| item | wall [s] |")
    print("|---|---|")
    for k, v in ctx.wall.items():
        print(f"| {k} | {v:.1f} |")
    print(f"\noutputs in {out}")


if __name__ == "__main__":
    main()
