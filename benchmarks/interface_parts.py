"""Issue 23 (item 5): the interface coupling for every part, against the reference solver.

* the paper's end-effector (fig5, fig6) against a transient body region of ISO/TS 15066 (``obstacle = 1``: the
  hand, k_o 75e3 N/m, m_o 0.6 kg; the chest, 25e3 N/m, 40 kg), ``builtin:BistableEndEffectorIfm``;
* the rigid end-effector (fig4) with its interface model, ``builtin:RigidEndEffectorIfm``;

each with ``builtin:RobotIfm`` and ``coupling = "interface"`` at 12 ms and 1 ms, and with the averaged coupling
at 12 ms for comparison (``scenario_system``), against :mod:`eecosim.models.reference` with the same parameters:
peak contact force, peak robot force, working mode, and the wall time per simulated second (FMU loading included,
best of ``--repeat`` runs; native FMI 2.0 FMUs, ``EECOSIM_FMUS=native``). ``python benchmarks/interface_parts.py
[--out FILE.md]`` (about a minute on 2 cores).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

from eecosim.models.body_regions import obstacle_parameters, region
from eecosim.models.reference import run_scenario
from eecosim.models.scenarios import scenario
from eecosim.paper.collision import run_collision
from eecosim.paper.metrics import compute_metrics
from eecosim.paper.systems import scenario_system

CASES = (("fig5", "hand"), ("fig5", "chest"), ("fig6", "hand"), ("fig6", "chest"), ("fig4", None))
RUNS = (("interface", 12e-3), ("interface", 1e-3), ("averaged", 12e-3))


def _overrides(body: str | None) -> dict:
    return obstacle_parameters(region(body), "transient") if body else {}


def run(name: str, body: str | None, coupling: str, step: float, repeat: int) -> tuple[dict | None, float, str]:
    os.environ["EECOSIM_FMUS"] = "native"
    best, metrics = math.inf, None
    for _ in range(repeat):
        try:
            t0 = time.perf_counter()
            res = run_collision(scenario_system(name, step=step, coupling=coupling, **_overrides(body)))
            wall = time.perf_counter() - t0
        except Exception as exc:   # the averaged coupling of the rigid tool at 12 ms: a non-finite force
            return None, math.nan, f"{type(exc).__name__}: {str(exc).split(' (component')[0]}"
        metrics = res.metrics()
        best = min(best, wall / res.meta["stop_time"])
    return metrics, best, ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (the best wall time is kept)")
    ap.add_argument("--out", default=None, help="also write the table to this markdown file")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    lines = [f"Written by `python benchmarks/interface_parts.py` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}). "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
             f"{platform.python_version()}; load average at start {load0[0]:.2f}. Native FMI 2.0 FMUs.", "",
             "| scenario | obstacle | coupling | step | peak contact force | peak robot force | mode (cosim = ref) | "
             "wall / simulated s |", "|---|---|---|---|---|---|---|---|"]
    for name, body in CASES:
        sc = scenario(name, **_overrides(body))
        ref = compute_metrics(run_scenario(sc).to_pandas(), C2=sc.params.C2)
        for coupling, step in RUNS:
            m, w, failed = run(name, body, coupling, step, a.repeat)
            what = f"transient {body}" if body else "wall"
            if m is None:
                lines.append(f"| `{name}` | {what} | {coupling} | {step * 1e3:g} ms | **fails**: {failed} | | | |")
                continue
            dc = 100 * (m["peak_contact_force"] / ref["peak_contact_force"] - 1)
            dr = 100 * (m["peak_robot_force"] / ref["peak_robot_force"] - 1)
            ok = "" if m["mode"] == ref["mode"] else " **wrong**"
            lines.append(f"| `{name}` | {what} | {coupling} | {step * 1e3:g} ms | {dc:+.4f} % "
                         f"({ref['peak_contact_force']:.4g} N) | {dr:+.4f} % ({ref['peak_robot_force']:.4g} N) | "
                         f"{m['mode']} = {ref['mode']}{ok} | {w:.3f} s |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
