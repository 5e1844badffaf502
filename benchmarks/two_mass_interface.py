"""Issue 23 (items 3, 4): the two-mass robot and the n-state interface model against the reference solver.

For fig5, fig6, fig12:

* ``two-mass, interface``: the scenario's system file as a user gets it (``builtin:RobotIfm``,
  ``builtin:BistableEndEffectorIfm``, ``coupling = "interface"``) with the robot's geared axis set
  (``--set robot.m_m=4.2 --set robot.k_g=3.3e6 --set robot.c_g=263``, :data:`eecosim.models.params.TWO_MASS`): the
  RobotIfm exports its exact n-state model (ifm_n = 4), at 1 ms and 12 ms, against ``eecosim.models.reference``
  with the same two-mass robot;
* ``two-mass, averaged``: the plain averaged coupling (``scenario_system``, builtin:Robot) with the same robot, for
  comparison;
* ``one-mass, interface``: Table 3's robot (the one-mass contract) at 1 ms and 12 ms, against the one-mass
  reference ("nothing lost").

Peak contact force, peak robot force, working mode, and the wall time per simulated second (FMU loading included,
best of ``--repeat`` runs; native FMI 2.0 FMUs, ``EECOSIM_FMUS=native``). ``python benchmarks/two_mass_interface.py
[--out FILE.md]`` (about 2 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

from eecosim.engine.run import apply_overrides
from eecosim.models.params import TWO_MASS
from eecosim.models.reference import run_scenario
from eecosim.models.scenarios import scenario
from eecosim.paper.collision import run_collision
from eecosim.paper.metrics import compute_metrics
from eecosim.paper.systems import find_system, scenario_system

NAMES = ("fig5", "fig6", "fig12")


def stop_for(name: str, step: float) -> float:
    return round(math.ceil(round(scenario(name).stop_time, 6) / step - 1e-9) * step, 9)


def run(name: str, step: float, two_mass: bool, coupling: str, repeat: int) -> tuple[dict, float]:
    os.environ["EECOSIM_FMUS"] = "native"
    base = find_system(name) if coupling == "interface" else scenario_system(name, step=step)
    sets = {f"robot.{k}": v for k, v in TWO_MASS.items()} if two_mass else {}
    stop = stop_for(name, step)
    best, metrics = math.inf, None
    for _ in range(repeat):
        res = run_collision(apply_overrides(base, step=step, stop_time=stop, sets=sets))
        metrics = res.metrics()
        best = min(best, res.meta["wall_time_s"] / stop)
    return metrics, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(NAMES))
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (the best wall time is kept)")
    ap.add_argument("--out", default=None, help="also write the table to this markdown file")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    lines = [f"Written by `python benchmarks/two_mass_interface.py` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}). "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
             f"{platform.python_version()}; load average at start {load0[0]:.2f}. Native FMI 2.0 FMUs.", "",
             "| scenario | robot | coupling | step | peak contact force | peak robot force | mode (cosim = ref) | "
             "wall / simulated s |", "|---|---|---|---|---|---|---|---|"]
    cases = [(True, "interface", 12e-3), (True, "interface", 1e-3), (True, "averaged", 12e-3),
             (False, "interface", 12e-3), (False, "interface", 1e-3)]
    for name in a.names:
        refs = {}
        for two in (True, False):
            sc = scenario(name, **(TWO_MASS if two else {}))
            refs[two] = compute_metrics(run_scenario(sc).to_pandas(), C2=sc.params.C2)
        for two, coupling, step in cases:
            m, w = run(name, step, two, coupling, a.repeat)
            ref = refs[two]
            dc = 100 * (m["peak_contact_force"] / ref["peak_contact_force"] - 1)
            dr = 100 * (m["peak_robot_force"] / ref["peak_robot_force"] - 1)
            ok = "" if m["mode"] == ref["mode"] else " **wrong**"
            lines.append(f"| {name} | {'two-mass' if two else 'one-mass'} | {coupling} | {step * 1e3:g} ms | "
                         f"{dc:+.3f} % | {dr:+.3f} % | {m['mode']} = {ref['mode']}{ok} | {w:.4f} s |")
            print(lines[-1], flush=True)
    load1 = os.getloadavg()
    lines += ["", f"_errors against `eecosim.models.reference` with the same robot; load average at start "
                  f"{load0[0]:.2f}, at end {load1[0]:.2f}_"]
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write("# Two-mass robot, n-state interface model (issue 23)\n\n" + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
