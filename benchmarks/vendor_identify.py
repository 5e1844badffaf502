"""Issue 23: a vendor robot as it comes, identified by the master at its own 12 ms cycle, and at 3 and 1 ms.

VendorRobotScan (tests/vendor/vendor_robot_scan.c: C, FMI 2.0 co-simulation, Table 3's single-mass robot in mm,
mm/s and kN positive towards the obstacle, its position from a 500 mm home, its own names, no ``ifm_*``
variables, FMU state get/set, latched contact input read at its 12 ms scan) in the fig5, fig6 and fig12 systems
(tests/vendor/systems/fig*_vendor_scan.toml: our BistableEndEffectorIfm, native, Gauss-Seidel with the end-effector
first, ``coupling = "interface"`` with ``identify = "robot.tcp_pos_mm, robot.tcp_vel_mm_s"``) against the same
system at 0.1 ms with the averaged coupling (same scan, so only the coupling differs): peak contact and robot force
errors at 12, 3 and 1 ms, with the response the robot misses inside each step carried by the master (D,
eecosim.engine.identify) and without it (``identify.CARRY_MISSED = False``), the working mode; at 12 ms the fit,
the master's probe steps, the wall time per simulated second (best of ``--repeat``, FMU loading included) and the
part of it spent identifying (probes and fits: Identifier.before_step and after_step), the averaged coupling at
12 ms for comparison (what the master fell back to before). The same in two modes (``TWO_MASS`` of
tests/vendor/scan_cases.py: a 1 kg flange on a 2000 N/mm spring to the 7.4 kg link, a 4.2 ms mode inside the
step): the master fits the two-mass chain (``fit``: states and the probe responses' residual; at 1 ms one mass fits
the 1 ms window within the tolerance and is kept), and for comparison what the one-mass fit alone gives at 12 ms
(``identify.MAX_MASSES = 1``). The fits run with one BLAS thread (eecosim.engine.blas), whatever the environment.
``python benchmarks/vendor_identify.py [--repeat N]`` (about two minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import _common  # noqa: F401  (puts the repository first on sys.path)
from _common import load, load_note, machine, table

from eecosim.engine import identify
from eecosim.engine.formats.toml import load_toml
from eecosim.engine.run import apply_overrides
from eecosim.paper.collision import run_collision
from tests.vendor.build import build
from tests.vendor.scan_cases import NAMES, SYSTEMS, averaged, errors, system_file, two_mass

STEPS = (0.012, 0.003, 0.001)    # s


class _Clock:
    """Time spent in the identifier (its before_step and after_step), summed over a run."""

    def __init__(self):
        self.total = 0.0

    def __enter__(self):
        self.keep = identify.Identifier.before_step, identify.Identifier.after_step
        clock = self

        def timed(f):
            def g(*a, **k):
                t0 = time.perf_counter()
                try:
                    return f(*a, **k)
                finally:
                    clock.total += time.perf_counter() - t0
            return g

        identify.Identifier.before_step, identify.Identifier.after_step = (timed(f) for f in self.keep)
        return self

    def __exit__(self, *exc):
        identify.Identifier.before_step, identify.Identifier.after_step = self.keep


def timed(system, repeat: int):
    """(result, wall per simulated second, of which identifying), the best of ``repeat`` runs."""
    best = None
    for _ in range(repeat):
        with _Clock() as clock:
            t0 = time.perf_counter()
            res = run_collision(system)
            w = time.perf_counter() - t0
        if best is None or w < best[1]:
            best = (res, w, clock.total)
    res, w, ident = best
    return res, w / system.stop_time, ident / system.stop_time


def _with(name: str, value, run, *args):
    keep = getattr(identify, name)
    setattr(identify, name, value)
    try:
        return run(*args)
    finally:
        setattr(identify, name, keep)


def _system(name: str, d: str, two: bool, step: float | None = None):
    system = load_toml(system_file(name, d))
    if two:
        two_mass(system)
    return system if step is None else apply_overrides(system, step=step)


def section(repeat: int = 1) -> str:
    l0 = load()
    rows, steps = [], []
    with tempfile.TemporaryDirectory(prefix="vendor_identify_") as d:
        build("VendorRobotScan", d)
        for f in SYSTEMS.glob("*_vendor_scan.toml"):
            shutil.copy(f, Path(d) / f.name)
        for two in (False, True):
            robot = "two masses" if two else "one mass"
            for name in NAMES:
                system = _system(name, d, two)
                res, w_id, w_probe = timed(system, repeat)
                ref, w_ref, _ = timed(averaged(system), repeat)
                avg, _, _ = timed(averaged(system, step=system.step), 1)
                mr, ma = ref.metrics(), avg.metrics()
                ac, ar = errors(ma, mr)
                rec = res.meta["interface"][0]
                fit = rec["fit"]
                if two:
                    oc, orr = errors(_with("MAX_MASSES", 1, run_collision, _system(name, d, two)).metrics(), mr)
                    one = f"{oc:+.3%} / {orr:+.3%} (residual {fit['residual_one_mass']:.2g})"
                else:
                    one = "(the same)"
                rows.append([f"{name}, {robot}", f"{mr['peak_contact_force']:.4g} N / {mr['peak_robot_force']:.4g} N",
                             f"{fit['states']} ({fit['residual']:.1g})", one, rec.get("probe_steps"),
                             f"{w_id:.3f} s ({w_probe:.3f} s)", f"{w_ref:.3f} s",
                             f"{ac:+.3%} / {ar * 100:+.4g} %", f"{ma['mode']}"])
                for h in STEPS:
                    r = res if h == system.step else run_collision(_system(name, d, two, h))
                    b = _with("CARRY_MISSED", False, run_collision, _system(name, d, two, h))
                    mh, mb = r.metrics(), b.metrics()
                    (dc, dr), (bc, br) = errors(mh, mr), errors(mb, mr)
                    steps.append([f"{name}, {robot}", f"{h * 1e3:g} ms", r.meta["interface"][0]["fit"]["states"],
                                  f"{dc:+.3%} / {dr:+.3%}", f"{mh['mode']} = {mr['mode']}" if mh["mode"] == mr["mode"]
                                  else f"**{mh['mode']} != {mr['mode']}**", f"{bc:+.3%} / {br:+.3%}"])
                print(f"{name}, {robot}: done", file=sys.stderr, flush=True)
    head = ["scenario, robot", "reference peaks (0.1 ms, averaged)", "states at 12 ms (fit residual)",
            "one-mass fit only at 12 ms: contact / robot", "probe steps at 12 ms",
            "wall / simulated s, identified 12 ms (of which identifying)", "wall / simulated s, reference 0.1 ms",
            "averaged at 12 ms: contact / robot", "averaged mode"]
    head_steps = ["scenario, robot", "step", "states", "identified: contact / robot force error",
                  "mode (= ref)", "without D (the missed response not carried): contact / robot"]
    return "\n\n".join(["## Vendor robot identified at its 12 ms scan, and at 3 and 1 ms (issue 23)", machine(),
                        table(head_steps, steps), table(head, rows), load_note(l0)])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=1, help="runs per timing (best is kept)")
    args = p.parse_args(argv)
    print(section(args.repeat))
    return 0


if __name__ == "__main__":
    sys.exit(main())
