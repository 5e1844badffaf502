"""Benchmark: issue 25's ratios -- fig5 in one process (steady state) and as a whole command, the CLI's import.

    python benchmarks/steady_state.py [--repeat 7] [--quick] [--profile]

1. **Steady state in one process.** ``run_system`` of fig5's system file (what ``builtin:<Name>`` names: the
   native FMI 2.0 FMUs where a C compiler is found; Gauss-Seidel, interface coupling, every output recorded at
   every point) called again and again in this process after one warm-up run, against
   ``eecosim.models.reference.run_scenario`` in the same process, round-robin, ``--repeat`` of each. The whole
   ``run_system`` call is timed: loading, extraction, preflight, the run, teardown and the DataFrame. Ratios from
   the best runs (the least disturbed by other processes), medians beside. ``meta.json``'s ``loop`` says whether
   the compiled kernel ran the steps (eecosim.engine.kernel) and, where not, why.
2. **The command.** ``eecosim run fig5 --json`` against ``eecosim reference fig5 --json``, each a fresh process,
   wall time from the parent, median and best of ``--repeat``; with the interpreter's bytecode cache on
   (``PYTHONPYCACHEPREFIX`` in a temporary folder: what an installed package has; ``PYTHONDONTWRITEBYTECODE``
   removed from the child's environment); beside it the child's CPU time (user + system, from the parent's
   ``RUSAGE_CHILDREN``), which other processes on the machine disturb less than the wall time.
3. **The CLI's import.** ``python -c "import eecosim.cli"``'s import time measured inside the child (best and
   median of ``--repeat``), bytecode cache as in 2.
4. ``--profile``: cProfile of one steady-state fig5 ``run_system``, the 25 largest cumulative entries.
5. ``--fmi3``: 1. with fig5's FMUs replaced by the native FMI 3.0 ones (early return at the contact events and
   event mode: the steps the kernel hands to the Python loop), the compiled kernel against the Python loop
   (``EECOSIM_KERNEL=off``: what every FMI 3.0 run used before the kernel covered FMI 3.0) and the reference,
   round-robin in one process; the same bits checked. ``--fmi3-only``: that section alone.

Targets (issue 25): 1. >= 20x the reference; 2. >= 5x; 3. <= 0.1 s.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import _common as C

PYCACHE = os.path.join(tempfile.gettempdir(), "eecosim-bench-pycache")


def _child_env(extra: dict | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = PYCACHE
    env["PYTHONPATH"] = os.pathsep.join([str(C.SRC)] + [p for p in os.environ.get("PYTHONPATH", "").split(
        os.pathsep) if p])
    env.update(extra or {})
    return env


def steady(repeat: int, name: str = "fig5") -> dict:
    from eecosim.engine.run import run_system
    from eecosim.models.reference import run_scenario
    from eecosim.models.scenarios import scenario
    from eecosim.paper.systems import find_system

    system = find_system(name)
    r = run_system(system)       # warm-up: imports, the FMUs built or found, first load of the binaries
    run_scenario(scenario(name))
    cos, ref = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run_system(system)
        cos.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        run_scenario(scenario(name))
        ref.append(time.perf_counter() - t0)
    return {"cosim": (statistics.median(cos), min(cos)), "reference": (statistics.median(ref), min(ref)),
            "loop": r.meta.get("loop"), "reasons": _loop_reasons(r.meta), "rows": len(r.frame),
            "columns": len(r.frame.columns),
            "fmus": {k: os.path.basename(v["path"] or "") for k, v in r.meta["fmus"].items()}}


def _loop_reasons(meta: dict) -> list[str]:
    return [f["reason"] for f in meta.get("fallbacks", []) if f.get("where") == "loop"]


def steady_fmi3(repeat: int, name: str = "fig5") -> dict:
    """fig5 on the native FMI 3.0 FMUs: the kernel, the Python loop (EECOSIM_KERNEL=off), the reference."""
    from dataclasses import replace

    from eecosim.engine.run import run_system
    from eecosim.models.reference import run_scenario
    from eecosim.models.scenarios import scenario
    from eecosim.paper.systems import find_system

    base = find_system(name)
    system = replace(base, components=[replace(c, fmu=f"{c.fmu}_native_fmi3") for c in base.components])
    old = os.environ.get("EECOSIM_KERNEL")
    times = {"kernel": [], "python": [], "reference": []}
    res = {}
    try:
        for mode in ("on", "off"):       # warm-up
            os.environ["EECOSIM_KERNEL"] = mode
            run_system(system)
        run_scenario(scenario(name))
        for _ in range(repeat):
            for label, mode in (("kernel", "on"), ("python", "off")):
                os.environ["EECOSIM_KERNEL"] = mode
                t0 = time.perf_counter()
                res[label] = run_system(system)
                times[label].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_scenario(scenario(name))
            times["reference"].append(time.perf_counter() - t0)
    finally:
        if old is None:
            os.environ.pop("EECOSIM_KERNEL", None)
        else:
            os.environ["EECOSIM_KERNEL"] = old
    k, p = res["kernel"], res["python"]
    return {"times": {x: (statistics.median(v), min(v)) for x, v in times.items()},
            "same": bool(k.frame.equals(p.frame)), "loop": k.meta["loop"], "reasons": _loop_reasons(k.meta),
            "early": k.meta["early_return"]["count"], "events": k.meta["event_mode"], "rows": len(k.frame),
            "fmus": {c: os.path.basename(v["path"] or "") for c, v in k.meta["fmus"].items()}}


def section_fmi3(repeat: int = 7) -> str:
    l0 = C.load()
    s = steady_fmi3(repeat)
    (km, kb), (pm, pb), (rm, rb) = (s["times"][x] for x in ("kernel", "python", "reference"))
    return "\n".join([
        "### Issue 25: fig5 on the native FMI 3.0 FMUs, steady state in one process", "",
        f"Script `benchmarks/steady_state.py --fmi3`; {repeat} runs of each, round-robin; FMUs "
        f"{', '.join(f'{k}: `{v}`' for k, v in s['fmus'].items())}; {s['rows']} rows; {s['early']} early returns, "
        f"events in event mode {s['events']}; the kernel handed {s['loop'].get('handed_back')} steps to the Python "
        f"loop; loop: {s['loop'].get('kind')}{' (' + '; '.join(s['reasons']) + ')' if s['reasons'] else ''}; "
        f"the kernel's rows equal the Python loop's bit for bit: {s['same']}.", "",
        C.table(["what", "median [ms]", "best [ms]"],
                [["fig5 FMI 3.0, compiled kernel (after)", f"{km * 1e3:.1f}", f"{kb * 1e3:.1f}"],
                 ["fig5 FMI 3.0, Python loop (before: EECOSIM_KERNEL=off)", f"{pm * 1e3:.1f}", f"{pb * 1e3:.1f}"],
                 ["fig5 reference (run_scenario)", f"{rm * 1e3:.1f}", f"{rb * 1e3:.1f}"]]), "",
        f"- The kernel against the Python loop: **{pb / kb:.1f}x** best ({pm / km:.1f}x medians); against the "
        f"reference: **{rb / kb:.1f}x** best ({rm / km:.1f}x medians; before {rb / pb:.1f}x / {rm / pm:.1f}x): "
        f"{_verdict(rb / kb, 20)} (target >= 20x).", "", C.load_note(l0), ""])


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def command(args: list[str]) -> tuple[float, float]:
    """(wall time from the parent, CPU time of the child: user + system) of ``eecosim ARGS`` [s]."""
    c0 = _children_cpu()
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "eecosim.cli", *args], capture_output=True, text=True,
                       env=_child_env(), cwd=str(C.SRC))
    wall = time.perf_counter() - t0
    cpu = _children_cpu() - c0
    if p.returncode:
        raise RuntimeError(f"eecosim {' '.join(args)} failed: {p.stderr[-2000:]}")
    json.loads(p.stdout.strip().splitlines()[-1])
    return wall, cpu


def import_time() -> float:
    code = "import time; t = time.perf_counter(); import eecosim.cli; print(time.perf_counter() - t)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_child_env(),
                       cwd=str(C.SRC), check=True)
    return float(p.stdout)


def commands(repeat: int) -> dict:
    cases = {"eecosim run fig5": ["run", "fig5", "--json"], "eecosim reference fig5": ["reference", "fig5", "--json"]}
    for args in cases.values():
        command(args)   # warm-up: the bytecode cache, the OS's file cache
    import_time()
    ts = {label: [] for label in cases}
    cpu = {label: [] for label in cases}
    imp = []
    for _ in range(repeat):
        for label, args in cases.items():
            w, c = command(args)
            ts[label].append(w)
            cpu[label].append(c)
        imp.append(import_time())
    ts["import eecosim.cli (in the child)"] = imp
    out = {label: (statistics.median(v), min(v)) for label, v in ts.items()}
    out["cpu"] = {label: (statistics.median(v), min(v)) for label, v in cpu.items()}
    return out


def profile(name: str = "fig5") -> str:
    import cProfile
    import io
    import pstats

    from eecosim.engine.run import run_system
    from eecosim.paper.systems import find_system

    system = find_system(name)
    run_system(system)
    pr = cProfile.Profile()
    pr.enable()
    run_system(system)
    pr.disable()
    out = io.StringIO()
    pstats.Stats(pr, stream=out).sort_stats("cumulative").print_stats(25)
    return out.getvalue()


def _verdict(x: float, target: float, above: bool = True) -> str:
    ok = x >= target if above else x <= target
    return "**met**" if ok else "**missed**"


def section(quick: bool = False, repeat: int = 7, with_profile: bool = False) -> str:
    repeat = 2 if quick else repeat
    l0 = C.load()
    s = steady(repeat)
    cmd = commands(repeat)
    cm, cb = s["cosim"]
    rm, rb = s["reference"]
    loop = {"kind": (s["loop"] or {}).get("kind", "?"), "fallbacks": s["reasons"]}
    out = ["### Issue 25: fig5 in one process, the command, the CLI's import", "",
           f"Script `benchmarks/steady_state.py` (its docstring defines every figure); {repeat} runs of each, "
           f"round-robin; FMUs {', '.join(f'{k}: `{v}`' for k, v in s['fmus'].items())}; "
           f"{s['rows']} rows x {s['columns']} columns recorded; loop: "
           f"{loop.get('kind', '?')}{' (' + '; '.join(loop.get('fallbacks', [])) + ')' if loop.get('fallbacks') else ''}.",
           "", C.table(["what", "median [ms]", "best [ms]"],
                       [["fig5 run_system, steady state", f"{cm * 1e3:.1f}", f"{cb * 1e3:.1f}"],
                        ["fig5 reference (run_scenario)", f"{rm * 1e3:.1f}", f"{rb * 1e3:.1f}"]]), "",
           f"- Steady state against the reference: **{rb / cb:.1f}x** on the best runs ({rm / cm:.1f}x on medians): "
           f"{_verdict(rb / cb, 20)} (target >= 20x).", "",
           C.table(["command (fresh process, bytecode cache on)", "median [s]", "best [s]", "CPU median [s]",
                    "CPU best [s]"],
                   [[k, f"{m:.3f}", f"{b:.3f}"] + ([f"{cmd['cpu'][k][0]:.3f}", f"{cmd['cpu'][k][1]:.3f}"]
                                                   if k in cmd["cpu"] else ["", ""])
                    for k, (m, b) in cmd.items() if k != "cpu"]), ""]
    rm_, rb_ = cmd["eecosim run fig5"]
    fm_, fb_ = cmd["eecosim reference fig5"]
    im, ib = cmd["import eecosim.cli (in the child)"]
    (rcm, rcb), (fcm, fcb) = cmd["cpu"]["eecosim run fig5"], cmd["cpu"]["eecosim reference fig5"]
    out += [f"- `eecosim run fig5` against `eecosim reference fig5`: **{fm_ / rm_:.1f}x** on medians "
            f"({fb_ / rb_:.1f}x best): {_verdict(fm_ / rm_, 5)} (target >= 5x); in CPU time (user + system "
            f"of the child, less disturbed by other processes) {fcm / rcm:.1f}x on medians ({fcb / rcb:.1f}x best).",
            f"- `import eecosim.cli`: {im * 1e3:.0f} ms median ({ib * 1e3:.0f} ms best): "
            f"{_verdict(im, 0.1, above=False)} (target <= 0.1 s).", "", C.load_note(l0), ""]
    if with_profile:
        out += ["```", profile(), "```", ""]
    return "\n".join(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--fmi3", action="store_true", help="also fig5 on the native FMI 3.0 FMUs: kernel vs Python loop")
    ap.add_argument("--fmi3-only", action="store_true", help="only the FMI 3.0 section")
    a = ap.parse_args(argv)
    repeat = 2 if a.quick else a.repeat
    if not a.fmi3_only:
        print(section(quick=a.quick, repeat=a.repeat, with_profile=a.profile))
    if a.fmi3 or a.fmi3_only:
        print(section_fmi3(repeat))


if __name__ == "__main__":
    main()
