"""Benchmark 4: sweep throughput with 1 and 2 local workers and on a Dask LocalCluster (2 workers).

    python benchmarks/sweep_throughput.py [--points 22] [--cosim-points 400] [--repeat 1] [--quick]

Runs ``eecosim.studies.runner.run_sweep`` (its public API only) over points of the Fig. 7/11 map grid (V_c x m_t of Fig. 5)
for the co-simulation task and the reference task, each into a fresh folder (nothing resumed), and reports points per
second and the speed-up from 1 to 2 workers (targets: issue 9 >= 1.8, issue 25 >= 1.9). The Dask cluster is started
once, before its timing (processes, one thread each); the sweep's own start-up (pool creation, FMU build check) is
inside the timing, as a user sees it.

Points: the reference task ``--points`` (22; a point takes ~1.5 s); the co-simulation task ``--cosim-points`` (400):
a fig5 co-simulation point takes ~15-20 ms in the compiled loop, so 22 of them (~0.4 s) measure mostly the sweep's
fixed start (the pool, a worker's fork and its first point's set-up, ~0.1-0.2 s), not a user's sweep of many points.
More than the map's 44 points: the same m_t values with V_c on a 1 mm/s grid (0.05 to 0.3 m/s).

``--repeat N``: the 1- and 2-worker sweeps of each task run N times, alternately, and the table gives their medians
and the median of the N speed-ups (a 2-core virtual machine's speed drifts by 20-30 % between two sweeps of a few
seconds; alternating pairs keep the drift out of the ratio).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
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
    if n > len(pts):   # many points: V_c every 1 mm/s
        fine = [{"V_c": round(0.05 + 0.001 * k, 3), "m_t": m} for m in (0.25, 0.5, 0.75, 1.0) for k in range(251)]
        return fine[:n]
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


def section(quick: bool = False, n_points: int = 22, cosim_points: int = 400, only: str | None = None,
            repeat: int = 1) -> str:
    from eecosim.fmus.build import ensure_fmus

    ensure_fmus()
    load0 = C.load()
    counts = {"cosim": 4 if quick else cosim_points, "reference": n_points}
    tasks = ("cosim",) if quick else (only,) if only else ("cosim", "reference")
    rows = []
    for task in tasks:   # the local pool first, with no Dask cluster alive (its processes' heartbeats take CPU)
        n = counts[task]
        points = grid(n)
        # untimed: starts this process's forkserver (the pool's workers fork from it; eecosim.studies.pool),
        # which the first timed sweep would pay alone
        timed_sweep(points[:2], task, workers=2)
        runs = []
        for _ in range(max(1, repeat)):
            runs.append((timed_sweep(points, task, workers=1), timed_sweep(points, task, workers=2)))
        w1 = statistics.median(r[0][0] for r in runs)
        w2 = statistics.median(r[1][0] for r in runs)
        su = statistics.median(r[0][0] / r[1][0] for r in runs)
        failed = sum(r[0][1] + r[1][1] for r in runs)
        rows.append([task, n, f"{w1:.2f}", f"{n / w1:.2f}", f"{w2:.2f}", f"{n / w2:.2f}", f"{su:.2f}",
                     "-", "-", "-", failed])
        if repeat > 1:
            rows[-1][6] += " (" + ", ".join(f"{a[0] / b[0]:.2f}" for a, b in runs) + ")"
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
        if client is not None:
            for row in rows:
                n, w1 = row[1], float(row[2])
                wd, fd = timed_sweep(grid(n), row[0], scheduler=client)
                row[7:11] = [f"{wd:.1f}", f"{n / wd:.2f}", f"{w1 / wd:.2f}", row[10] + fd]
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    for row in rows:
        row[10] = str(row[10])
    t = C.table(["task", "points", "1 worker [s]", "points/s", "2 workers [s]", "points/s", "speed-up 1 -> 2",
                 "Dask 2 workers [s]", "points/s", "speed-up vs 1", "failed points"], rows)
    su = min(float(r[6].split()[0]) for r in rows)
    verdict = "met" if su >= 1.8 else "missed"
    verdict25 = "met" if su >= 1.9 else "missed"
    note = f"\n\nDask not run: {dask_error}" if dask_error else ""
    sizes = ", ".join(f"{task} {counts[task]}" for task in tasks)
    return (f"### 4. Sweep throughput\n\n`eecosim.studies.runner.run_sweep` over points of the Fig. 7/11 grid (V_c x "
            f"m_t of Fig. 5; points: {sizes}), fresh output folders; the pool's start-up is inside the timing.\n\n"
            f"{t}\n\nTargets: speed-up from 1 to 2 workers >= 1.8 (issue 9), >= 1.9 (issue 25): {su:.2f} (the lower "
            f"of the tasks), **{verdict}** / **{verdict25}** (on 2 cores shared with other work the speed-up is "
            f"bounded by the free cores).{note}\n\n{C.load_note(load0)}\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=22, help="points of the reference task")
    ap.add_argument("--cosim-points", type=int, default=400, help="points of the co-simulation task")
    ap.add_argument("--only", choices=("cosim", "reference"), help="one task only")
    ap.add_argument("--repeat", type=int, default=1, help="1- and 2-worker sweeps of each task, alternately")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    print(section(quick=a.quick, n_points=a.points, cosim_points=a.cosim_points, only=a.only, repeat=a.repeat))


if __name__ == "__main__":
    main()
