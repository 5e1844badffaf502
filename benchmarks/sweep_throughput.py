"""Benchmark 4: sweep throughput with 1 and 2 local workers and on a Dask LocalCluster (2 workers).

    python benchmarks/sweep_throughput.py [--points 22] [--quick]

Runs ``eecosim.studies.runner.run_sweep`` (its public API only) over points of the Fig. 7/11 map grid (V_c x m_t of Fig. 5)
for the co-simulation task and the reference task, each into a fresh folder (nothing resumed), and reports points per
second and the speed-up from 1 to 2 workers (target of issue 9: >= 1.8). The Dask cluster is started once,
before its timing (processes, one thread each); the sweep's own start-up (pool creation, FMU build check) is
inside the timing, as a user sees it.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import _common as C


def grid(n: int) -> list[dict]:
    """The first ``n`` points of the Fig. 7/11 map grid (V_c 0.05:0.3:11 fastest, then m_t 0.25, 0.5, 0.75, 1):
    the stop time stays a whole number of 1 ms steps."""
    pts = [{"V_c": round(0.05 + 0.025 * k, 3), "m_t": m} for m in (0.25, 0.5, 0.75, 1.0) for k in range(11)]
    if n <= 11:   # spread over V_c
        ks = sorted({round(10 * i / max(n - 1, 1)) for i in range(n)})
        return [pts[k] for k in ks]
    return pts[:n]


def timed_sweep(points, task, workers=None, scheduler=None) -> tuple[float, int]:
    from eecosim.studies.runner import run_sweep

    out = Path(tempfile.mkdtemp(prefix="eecosim-bench4-"))
    try:
        t0 = time.perf_counter()
        recs = run_sweep(points, task, out, workers=workers, scheduler=scheduler, progress=False,
                         scenario_name="fig5")
        wall = time.perf_counter() - t0
    finally:
        shutil.rmtree(out, ignore_errors=True)
    failed = sum(1 for r in recs if r.get("status") != "ok")
    return wall, failed


def section(quick: bool = False, n_points: int = 22) -> str:
    from eecosim.fmus.build import ensure_fmus

    ensure_fmus()
    load0 = C.load()
    n = 4 if quick else n_points
    points = grid(n)
    tasks = ("cosim",) if quick else ("cosim", "reference")
    rows = []
    cluster = client = None
    dask_error = None
    try:
        try:
            from distributed import Client, LocalCluster

            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        except Exception as exc:  # no dask: the local rows only
            cluster = client = None
            dask_error = f"{type(exc).__name__}: {exc}"
        for task in tasks:
            # untimed: starts this process's forkserver (the pool's workers fork from it; eecosim.studies.pool),
            # which the first timed sweep would pay alone
            timed_sweep(points[:2], task, workers=2)
            w1, f1 = timed_sweep(points, task, workers=1)
            w2, f2 = timed_sweep(points, task, workers=2)
            row = [task, n, f"{w1:.1f}", f"{n / w1:.2f}", f"{w2:.1f}", f"{n / w2:.2f}", f"{w1 / w2:.2f}"]
            if client is not None:
                wd, fd = timed_sweep(points, task, scheduler=client)
                row += [f"{wd:.1f}", f"{n / wd:.2f}", f"{w1 / wd:.2f}"]
            else:
                row += ["-", "-", "-"]
            fails = f1 + f2 + (fd if client is not None else 0)
            row.append(str(fails))
            rows.append(row)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    t = C.table(["task", "points", "1 worker [s]", "points/s", "2 workers [s]", "points/s", "speed-up 1 -> 2",
                 "Dask 2 workers [s]", "points/s", "speed-up vs 1", "failed points"], rows)
    su = min(float(r[6]) for r in rows)
    verdict = "met" if su >= 1.8 else "missed"
    note = f"\n\nDask not run: {dask_error}" if dask_error else ""
    return (f"### 4. Sweep throughput\n\n`eecosim.studies.runner.run_sweep` over {n} points of the Fig. 7/11 grid (V_c x "
            f"m_t of Fig. 5), fresh output folders; the pool's start-up is inside the timing.\n\n{t}\n\n"
            f"Target (issue 9): speed-up >= 1.8 from 1 to 2 workers: "
            f"{su:.2f}, **{verdict}** (on 2 cores shared with other work the speed-up is bounded by the free "
            f"cores).{note}\n\n{C.load_note(load0)}\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=22)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    print(section(quick=a.quick, n_points=a.points))


if __name__ == "__main__":
    main()
