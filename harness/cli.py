"""The ``eecosim`` command line.

    eecosim reference NAME [--json] [--set NAME=VALUE ...] [--out DIR] [--reading worst_case|sampled]
    eecosim run SYSTEM [--step H] [--algorithm jacobi|gauss-seidel] [--stop T] [--out DIR] [--set C.V=X] [--json]
    eecosim info FMU
    eecosim export-ssp SYSTEM OUT.ssp [--step H] [--stop T] [--set C.V=X]
    eecosim sensitivity SCENARIO [--steps START:STOP:COUNT] [--algorithm ..] [--early-return off,on] [--tol 0.01]
                        [--out DIR]
    eecosim build-fmus [--out-dir DIR] [--force]
    eecosim envelope [--end-effector bistable|rigid|both] [--obstacle NAME[:clamped]]... [--set NAME=VALUE] [--json]
    eecosim design [--obstacle NAME[:clamped]]... [--free m_t] [--bound NAME=LO:HI] [--set NAME=VALUE] [--json]
    (harness/safety/cli.py has their options)

Errors print one line on stderr (``--debug`` shows the traceback) and exit with the code of their outcome
(eecosim.engine.errors.EXIT_CODES, the table of docs/faults.md): 0 complete (also with warnings, or recovered), 1 failed
(model error, non-finite value; sweeps: a failed point), 2 bad input (configuration, unloadable FMU, usage), 3
terminated by an FMU, 4 Fatal from an FMU, 5 out of memory, 6 timeout (an isolated FMU's call past its
step_timeout), 7 crash (an isolated FMU's process died; ``status``: a run folder whose process died), 8 metrics incomplete (``eecosim run``: the run
completed but a metric could not be computed, named with the ``signals`` entry to add), 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time

from eecosim.engine.errors import ConfigError


class UsageError(ConfigError):
    """Bad command-line input; the message names the argument."""


class _Parser(argparse.ArgumentParser):
    """argparse takes ``-1e-3`` (or ``-1e-3:1e-2:3``) after an option for another option and says "expected one
    argument"; here any word starting with a minus and a digit is a value (no option of ours looks like that), so
    the option's own check can say what is wrong with it. Subparsers are of this class too."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self._negative_number_matcher = re.compile(r"^-\.?\d")


def _number(what: str, unit: str = ""):
    """An argparse ``type``: a finite number > 0; the error names what the option is, e.g. "the step must be > 0 s,
    got -1e-3"."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{what} must be > 0{unit}, got {text}")
        return v
    return parse


def _parse_sets(items: list[str], dotted: bool = False) -> dict[str, float]:
    """``--set NAME=VALUE`` items (``component.variable=VALUE`` with ``dotted``) as a dict of floats."""
    form = "component.variable=VALUE" if dotted else "NAME=VALUE"
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name or (dotted and "." not in name):
            raise UsageError(f"--set expects {form}, got {item!r}")
        try:
            out[name.strip()] = _set_value(value) if dotted else float(value)
        except ValueError:
            raise UsageError(f"--set {name}: value {value!r} is not a number") from None
    return out


def _titled(title: str, sets: dict[str, float]) -> str:
    """A figure's title, with the ``--set`` overrides it was made with: a figure of changed parameters says so."""
    if not sets:
        return title
    shown = (f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sets.items())
    return f"{title}\nwith --set " + ", ".join(shown)


def _set_value(text: str):
    """A ``--set C.V=VALUE`` value for an FMU variable of any type: a whole number as an int (64-bit integers
    exactly), a number as a float, true/false as a Boolean, anything else as text (String; hex digits for a Binary);
    the preflight checks it against the variable's type."""
    t = text.strip()
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        pass
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    return t[1:-1] if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"" else text


def cmd_reference(args) -> int:
    """``eecosim reference``: with ``--out`` the command holds the folder's lock, like ``eecosim run``."""
    if args.out:
        from eecosim.engine.results import results_lock

        with results_lock(args.out):
            return _cmd_reference(args)
    return _cmd_reference(args)


def _cmd_reference(args) -> int:
    from eecosim.models.reference import run_scenario
    from eecosim.models.scenarios import scenario

    from eecosim.paper.metrics import compute_metrics, format_table

    sets = _parse_sets(args.set)
    sc = scenario(args.scenario, **sets)
    wall = time.perf_counter()
    res = run_scenario(sc, reading=args.reading)
    df = res.to_pandas()
    m = compute_metrics(df, C2=sc.params.C2)
    wall = time.perf_counter() - wall
    if args.out:
        from eecosim.paper.plotting import plot_collision
        from eecosim.engine.results import write_run

        meta = {"kind": "reference", "scenario": sc.name, "description": sc.description,
                "configuration": sc.configuration, "controller": args.reading, "stop_time": sc.stop_time,
                "t_hit_nominal": sc.t_hit, "params": sc.params.as_dict(), "solver": res.stats,
                "events": res.events, "wall_time_s": wall}
        paths = write_run(args.out, df, m, meta)
        png = plot_collision(df, m, f"{args.out}/{sc.name}.png",
                             title=_titled(f"{sc.name}: {sc.description} - monolithic reference", sets))
        if not args.json:
            print(f"wrote {paths['timeseries']}, {paths['metrics']}, {paths['meta']}, {png}")
    if args.json:
        print(json.dumps(m))
    else:
        print(f"{sc.name}: {sc.description} (reference solver, {wall:.2f} s)")
        print(format_table(m))
    return 0


def _print_metrics(m: dict, as_json: bool, header: str) -> None:
    from eecosim.paper.metrics import format_table

    if as_json:
        print(json.dumps(m))
    else:
        print(header)
        print(format_table(m))


def cmd_run(args) -> int:
    """``eecosim run``: with ``--out`` the whole command (run, metrics, figure) holds the folder's lock, so a
    second process writing there is refused before it loads anything (eecosim.engine.results.results_lock)."""
    if args.out:
        from eecosim.engine.results import results_lock

        with results_lock(args.out):
            return _cmd_run(args)
    return _cmd_run(args)


def _cmd_run(args) -> int:
    from eecosim.engine.run import apply_overrides
    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import find_system

    system = apply_overrides(find_system(args.system), step=args.step, stop_time=args.stop,
                             algorithm=args.algorithm, sets=_parse_sets(args.set, dotted=True),
                             isolate=args.isolate, step_timeout=args.step_timeout)
    out = args.out
    res = run_collision(system, out_dir=out, progress=not args.json,
                     strict=True if args.strict else None)
    w = res.meta.get("warnings") or {}
    if w.get("count"):
        first, last = w.get("first") or {}, w.get("last") or {}
        print(f"eecosim: {w['count']} warning(s); first: [{first.get('source')}] {first.get('message')}"
              + (f"; last: [{last.get('source')}] {last.get('message')}" if w["count"] > 1 else ""), file=sys.stderr)
    if res.status == "terminated_by_fmu":
        tb = res.meta.get("terminated_by") or {}
        print(f"eecosim: terminated by FMU: {tb.get('message')}; results up to t = {res.meta.get('last_time')} s "
              f"kept", file=sys.stderr)
    from eecosim.engine.errors import EXIT_CODES

    code = EXIT_CODES.get(res.status, 1)
    try:
        m = res.metrics()
    except Exception as exc:  # e.g. a system without a contact force: not a collision, no metrics at all
        m = None
        why = f"{type(exc).__name__}: {exc}"
        collision = "F_contact" in res.signal_columns()   # one that has a contact force should have metrics
        if args.json:
            print(json.dumps({"error": why}))
        else:
            print(f"{system.name}: no collision metrics ({why})")
    notes: list[str] = []
    if out and m is not None:
        from eecosim.paper.plotting import plot_collision

        png = plot_collision(res.signals(), m, f"{out}/{system.name}.png",
                             title=_titled(f"{system.name}: co-simulation, {system.algorithm}, step {system.step:g} s",
                                           _parse_sets(args.set, dotted=True)),
                             notes=notes)
        if not args.json:
            print(f"wrote {out}/timeseries.csv, {out}/metrics.json, {out}/meta.json, {png}")
    if m is not None:
        n_early = (res.meta.get("early_return") or {}).get("count") or 0
        _print_metrics(m, args.json, f"{system.name}: co-simulation ({system.algorithm}, step {system.step:g} s, "
                                     + (f"{n_early} early return(s), " if n_early else "")
                                     + f"{res.meta['wall_time_s']:.2f} s wall)")
    for n in notes:
        print(f"eecosim: note: {n}", file=sys.stderr)
    missing = (["all"] if collision else []) if m is None else list(m.get("incomplete") or {})
    if missing and code == 0:   # a run that did not complete keeps its own code
        where = "the 'incomplete' entry of the JSON" if args.json and m is not None else "above"
        print(f"eecosim: the run completed but its metrics are incomplete ({', '.join(missing)} not computed, "
              f"why and the signals entry to add: {where}); exit code {EXIT_CODES['metrics_incomplete']}",
              file=sys.stderr)
        return EXIT_CODES["metrics_incomplete"]
    return code


def cmd_status(args) -> int:
    """``eecosim status DIR``: the run's outcome, its error and what it recorded; exits with the outcome's code
    (a run still running: 0; one whose process died: ``crashed``)."""
    from eecosim.engine.errors import EXIT_CODES
    from eecosim.engine.results import read_meta

    meta = read_meta(args.folder)
    status = meta.get("status")
    if args.json:
        print(json.dumps(meta))
    else:
        err = meta.get("error") or {}
        rows = meta.get("rows")
        kept = "" if rows is None or status == "crashed" else f"; {rows} rows up to t = {meta.get('last_time')} s"
        print(f"{args.folder}: {status}" + (f": {err.get('message')}" if err.get("message") else "") + kept)
    return 0 if status == "running" else EXIT_CODES.get(status, 1)


def cmd_info(args) -> int:
    from eecosim.engine.slaves import make_slave

    s = make_slave(args.fmu, "info")
    try:
        md = s.md
        kind = "co-simulation" if md.coSimulation is not None else "Model Exchange (integrated by the harness)"
        print(f"{args.fmu}: {md.modelName} (FMI {md.fmiVersion} {kind}, "
              f"canGetAndSetFMUstate={s.can_save_state}, canInterpolateInputs={s.can_interpolate_inputs}"
              f"{', hasEventMode=True' if getattr(s, 'event_mode_used', False) else ''})")
        if md.description:
            print(f"  {md.description}")
        de = md.defaultExperiment
        if de is not None:
            print(f"  default experiment: start {de.startTime}, stop {de.stopTime}, step {de.stepSize}")
        rows = [(v.name, v.causality, v.type_name, v.unit or "", "" if v.start is None else str(v.start),
                 v.description) for v in s.variables.values()]
        causality = {m.name: m.causality for m in md.modelVariables}
        rows += [(n, causality.get(n, ""), f"{typ}{list(shape)}", "", "", "array (FMI 3.0 Dimension): not supported")
                 for n, (typ, shape) in getattr(s, "arrays", {}).items()]
        order = {"parameter": 0, "input": 1, "output": 2}
        rows.sort(key=lambda r: (order.get(r[1], 3), r[0].lower()))
        w = [max(len(r[i]) for r in rows + [("name", "causality", "type", "unit", "start", "")]) for i in range(5)]
        print("  " + "  ".join(h.ljust(w[i]) for i, h in enumerate(("name", "causality", "type", "unit", "start")))
              + "  description")
        for r in rows:
            print("  " + "  ".join(str(r[i]).ljust(w[i]) for i in range(5)) + "  " + r[5])
    finally:
        s.free()
    return 0


def cmd_export_ssp(args) -> int:
    """``eecosim export-ssp``: the system (scenario name or system file, with the overrides) as an SSP 1.0 archive
    (``.ssp``, FMUs embedded) or bare ``.ssd``; what SSP cannot carry (scenario events) is printed as a note."""
    import warnings

    from eecosim.engine.formats.ssp import SspExportWarning, export_notes, save_ssp
    from eecosim.engine.run import apply_overrides
    from eecosim.paper.systems import find_system

    system = apply_overrides(find_system(args.system), step=args.step, stop_time=args.stop,
                             sets=_parse_sets(args.set, dotted=True))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)   # printed below, once, as the command's notes
        path = save_ssp(system, args.out)
    for note in export_notes(system):
        print(f"eecosim: note: {note}", file=sys.stderr)
    print(f"wrote {path}")
    return 0


def cmd_sweep(args) -> int:
    """eecosim sweep: evaluate a grid in parallel, store each point as it finishes, resume; exit 1 if any failed."""
    from eecosim.studies.store import format_results
    from eecosim.paper.tasks import plan_sweep
    from eecosim.studies.runner import run_sweep

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if not args.grid and not args.points:
        raise UsageError("give the points: --grid NAME=SPEC ... or --points FILE.csv")
    for opt, v in (("--timeout", args.timeout), ("--memory-limit", args.memory_limit)):
        if v is not None and not v > 0:
            raise UsageError(f"{opt} must be > 0, got {v}")
    if args.retries is not None and args.retries < 0:
        raise UsageError(f"--retries must be >= 0, got {args.retries}")
    task, points, meta, out = plan_sweep(args.system, args.grid, reference=args.reference, step=args.step,
                                         out=args.out, points_file=args.points)
    wall = time.perf_counter()
    recs = run_sweep(points, task, out, workers=args.workers, scheduler=args.scheduler,
                     progress=not args.no_progress, retry_failed=args.retry_failed, meta=meta,
                     label=f"sweep {args.system}: {'reference' if args.reference else 'co-simulation'}",
                     timeout_s=args.timeout, memory_limit_mb=args.memory_limit,
                     **({} if args.retries is None else {"retries": args.retries}))
    wall = time.perf_counter() - wall
    failed = [r for r in recs if r["status"] != "ok"]
    print(format_results(recs))
    print(f"{len(recs)} points ({'reference solver' if args.reference else 'co-simulation'}), "
          f"{len(recs) - len(failed)} ok, {len(failed)} failed, {wall:.1f} s wall")
    if failed:
        cats: dict = {}
        for r in failed:
            cats[r.get("category") or "failed"] = cats.get(r.get("category") or "failed", 0) + 1
        print("failed by category: " + ", ".join(f"{c} {n}" for c, n in cats.items()))
    for r in failed[:5]:
        pt = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in r["point"].items())
        print(f"  failed point {pt}: {r['error']}")
    print(f"results: {out}/points.jsonl (eecosim.studies.store.load_results('{out}') gives a DataFrame)")
    return 1 if failed else 0


def cmd_reproduce(args) -> int:
    from eecosim.paper.reproduce import reproduce

    ctx = reproduce(args.names or ["all"], out_root=args.out, workers=args.workers, scheduler=args.scheduler,
                    cosim=not args.no_cosim)
    print(f"wrote {args.out}/summary.md and the figures in {args.out}/<figure>/ "
          f"({ctx.wall.get('total', 0):.0f} s)")
    if ctx.failed:
        print(f"eecosim reproduce: failed points in {', '.join(ctx.failed)} (left out of the maps; see "
              f"{args.out}/summary.md)", file=sys.stderr)
        return 1
    return 0


def cmd_sensitivity(args) -> int:
    """eecosim sensitivity: a scenario over macro steps x master settings vs the reference; writes the study."""
    from eecosim.paper.sensitivity import DIMENSIONS, OSCILLATOR, parse_choices, run_study, scenario_kind

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    kind = scenario_kind(args.scenario)
    choices = {d: parse_choices(d, getattr(args, d), kind) for d in DIMENSIONS}
    st = run_study(args.scenario, steps=args.steps, choices=choices, tol=args.tol, out_dir=args.out,
                   workers=args.workers, scheduler=args.scheduler, budget_s=args.budget,
                   progress=not args.no_progress)
    print(st.markdown, end="")
    where = "the exact solution" if args.scenario == OSCILLATOR else "the reference"
    print(f"wrote {st.out}/sensitivity.csv, {st.out}/sensitivity.md, {st.out}/sensitivity.png "
          f"({len(st.rows)} runs vs {where}, {st.wall:.0f} s)")
    return 1 if any(s["failed"] for s in st.summaries) else 0


def cmd_build_fmus(args) -> int:
    from eecosim.fmus import builtin

    return int(builtin.main(args if isinstance(args, list) else args.rest) or 0)


def build_parser() -> argparse.ArgumentParser:
    from eecosim.models.scenarios import SCENARIO_NAMES

    ap = _Parser(prog="eecosim", description="FMI co-simulation of a robot with a bi-stable "
                 "collision-mitigating end-effector")
    ap.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("reference", help="run a scenario with the monolithic reference solver and print metrics")
    r.add_argument("scenario", help=f"scenario name: {', '.join(SCENARIO_NAMES)}")
    r.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    r.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (SI units)")
    r.add_argument("--out", metavar="DIR", help="write time series, metrics, metadata and a figure here")
    r.add_argument("--reading", choices=("worst_case", "sampled"), default="worst_case",
                   help="controller reading of the sensor (default: the paper's worst case)")
    r.set_defaults(func=cmd_reference)
    r = sub.add_parser("run", help="co-simulate a system (scenario name or .toml/.ssp/.ssd file) and print metrics")
    r.add_argument("system", help=f"scenario name ({', '.join(SCENARIO_NAMES)}) or system file")
    r.add_argument("--step", type=_number("the step", " s"),
                   help="base communication step [s] (overrides the system file)")
    r.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"), help="master algorithm")
    r.add_argument("--stop", type=_number("the stop time", " s"), help="stop time [s]")
    r.add_argument("--out", metavar="DIR", help="write time series, metrics, metadata and a figure here")
    r.add_argument("--set", action="append", metavar="COMP.VAR=VALUE", help="override a parameter of a component")
    r.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    r.add_argument("--strict", action="store_true", help="an FMU Warning fails the run (FmuWarningError), and a coupling or option the "
                   "system asks for that would not be used refuses it before it starts (exit code 2)")
    r.add_argument("--isolate", action="store_true",
                   help="run every FMU in a child process of its own: a crash or hang in it ends the run cleanly "
                        "(docs/isolation.md)")
    r.add_argument("--step-timeout", type=_number("the step timeout", " s"), metavar="S",
                   help="with isolation: wall-time limit [s] of one FMI call of an isolated FMU")
    r.set_defaults(func=cmd_run)
    st = sub.add_parser("status", help="the outcome of a run folder (--out of eecosim run); a run whose process "
                                       "died is reported crashed")
    st.add_argument("folder", help="the run's folder")
    st.add_argument("--json", action="store_true", help="print meta.json (as corrected) as JSON")
    st.set_defaults(func=cmd_status)
    p = sub.add_parser("reproduce", help="reproduce the paper's figures and write results/summary.md")
    p.add_argument("names", nargs="*", help="figures: fig4 fig5 fig6 fig12 fig13 prototype fig7 fig8 fig9 fig10 "
                                           "fig11 fig14, or all (default)")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results)")
    p.add_argument("--workers", type=int, help="local worker processes for the maps (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address for the maps (tcp://host:port)")
    p.add_argument("--no-cosim", action="store_true", help="reference solver only (no FMUs)")
    p.set_defaults(func=cmd_reproduce)
    i = sub.add_parser("info", help="list an FMU's variables")
    i.add_argument("fmu", help=".fmu file")
    i.set_defaults(func=cmd_info)
    e = sub.add_parser("export-ssp", help="write a system as an SSP 1.0 archive (.ssp, FMUs embedded) or .ssd")
    e.add_argument("system", help=f"scenario name ({', '.join(SCENARIO_NAMES)}) or system file")
    e.add_argument("out", metavar="OUT.ssp", help="the file to write (.ssp or .ssd)")
    e.add_argument("--step", type=_number("the step", " s"), help="base communication step [s] (overrides the system "
                   "file)")
    e.add_argument("--stop", type=_number("the stop time", " s"), help="stop time [s]")
    e.add_argument("--set", action="append", metavar="COMP.VAR=VALUE", help="override a parameter of a component")
    e.set_defaults(func=cmd_export_ssp)
    w = sub.add_parser("sweep", help="evaluate a parameter grid in parallel (process pool or Dask), resumable")
    w.add_argument("system", help=f"scenario name ({', '.join(SCENARIO_NAMES)}; parameters by paper symbol) or "
                   "system file (parameters as component.variable)")
    w.add_argument("--grid", nargs="+", metavar="NAME=SPEC",
                   help="NAME=START:STOP:COUNT (inclusive) or NAME=V1,V2,... (SI units); the grid is their product")
    w.add_argument("--points", metavar="FILE.csv", help="the points as a CSV table instead of --grid: a header of "
                   "parameter names, one row per point (finite numbers, SI units)")
    w.add_argument("--reference", action="store_true", help="use the monolithic reference solver, not co-simulation")
    w.add_argument("--step", type=_number("the step", " s"),
                   help="co-simulation communication step [s] (default: the system's)")
    w.add_argument("--workers", type=int, help="local worker processes (default: the number of CPUs)")
    w.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    w.add_argument("--out", metavar="DIR", help="results folder (default sweeps/SYSTEM-TASK-HASH); resumed if it "
                   "exists")
    w.add_argument("--retry-failed", action="store_true", help="rerun points stored as failed")
    w.add_argument("--timeout", type=_number("--timeout", " s"), metavar="S",
                   help="wall-clock limit per point [s]: its worker is killed and the point recorded as timeout "
                   "(local workers)")
    w.add_argument("--memory-limit", type=_number("--memory-limit", " MB"), metavar="MB",
                   help="address-space limit of each local worker [MB] (RLIMIT_AS); a point over it is recorded as oom")
    w.add_argument("--retries", type=int, metavar="N", help="extra attempts for a point whose worker crashed, "
                   "timed out or ran out of memory (default 1; model errors are never retried)")
    w.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    w.set_defaults(func=cmd_sweep)
    q = sub.add_parser("sensitivity", help="step-size sensitivity of the master: macro steps x settings vs the "
                       "reference (sweep engine: parallel, resumable); writes runs/sensitivity/SCENARIO/ (or --out)")
    q.add_argument("scenario", help="fig5, fig6, fig12, prototype, or oscillator (split undamped two-mass "
                   "oscillator vs its exact solution)")
    q.add_argument("--steps", metavar="START:STOP:COUNT", help="log-spaced macro steps [s], inclusive, or a list "
                   "a,b,c; each is snapped to the nearest whole-ns divisor of the simulated time (default "
                   "1e-5:1e-2:13; oscillator 1e-4:1e-1:13)")
    q.add_argument("--algorithm", help="jacobi,gauss-seidel (default both; Gauss-Seidel steps the end-effector first)")
    q.add_argument("--extrapolation", help="0,1 (default both)")
    q.add_argument("--coupling", help="sampled,averaged,interface: force on the robot (default sampled,averaged; "
                                      "interface: the interface-model FMUs, eecosim.engine.interface)")
    q.add_argument("--adaptive", help="off,on: roll back steps where ee.F_contact or ee.sensor switches (default both;"
                   " oscillator: off)")
    q.add_argument("--flange", help="moving,held: v_r/a_r to the end-effector or not (default moving; held is the "
                   "plain zero-order-hold baseline)")
    q.add_argument("--early-return", help="off,on: FMI 3.0 early return at the contact onsets and the sensor trip; "
                   "runs the native FMI 3.0 FMUs (built when missing) with [system] early_return off or on (default: "
                   "not a dimension: the builtin FMUs, no early return)")
    q.add_argument("--tol", type=_number("--tol"), default=0.01,
                   help="relative tolerance on the peak forces (default 0.01)")
    q.add_argument("--budget", type=_number("--budget", " s"), default=900.0, metavar="S",
                   help="wall-time budget per run [s]; a run over it is aborted and reported unstable (default 900)")
    q.add_argument("--workers", type=int, help="local worker processes (default: the number of CPUs)")
    q.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    q.add_argument("--out", metavar="DIR", help="output folder (default runs/sensitivity/SCENARIO, git-ignored; the reviewed study: "
                   "--out results/sensitivity/SCENARIO); resumed")
    q.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    q.set_defaults(func=cmd_sensitivity)
    from eecosim.safety.cli import add_parsers

    add_parsers(sub, parse_sets=_parse_sets, usage_error=UsageError)
    b = sub.add_parser("build-fmus", help="build the .fmu files (see fmus/README.md)", add_help=False)
    b.add_argument("rest", nargs=argparse.REMAINDER)
    b.set_defaults(func=cmd_build_fmus)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    try:
        parser = build_parser()
        i = argv.index("build-fmus") if "build-fmus" in argv else -1
        if i >= 0 and all(a.startswith("-") for a in argv[:i]):
            # argparse's REMAINDER does not take a first argument that looks like an option (--out-dir, --force):
            # build-fmus parses its own arguments
            args = parser.parse_args(argv[:i + 1])
            args.rest = argv[i + 1:]
        else:
            args = parser.parse_args(argv)
        args.argv = [a for a in argv if a != "--debug"]
        return args.func(args)
    except KeyboardInterrupt:
        from eecosim.engine.errors import EXIT_CODES

        print("eecosim: interrupted", file=sys.stderr)
        return EXIT_CODES["interrupted"]
    except Exception as exc:  # one clear line unless --debug; the exit code says which kind of failure
        if debug:
            raise
        from eecosim.engine.errors import EXIT_CODES, CosimError, outcome_of

        print(f"eecosim: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        if isinstance(exc, CosimError):
            return EXIT_CODES.get(outcome_of(exc), 1)
        return 2


def entry() -> None:
    """The ``eecosim`` command: :func:`main`, then exit. After FMUs ran in this process the exit skips the C-level
    teardown (``os._exit`` once stdout and stderr are flushed): PythonFMU's runtime can corrupt the heap when its
    libraries are finalised at interpreter exit (seen once as "corrupted double-linked list", exit status -6, after
    a complete run; PythonFMU#229 reports invalid reads in finalizePythonInterpreter at exit). Everything the
    harness writes is closed by then."""
    code = main()
    fmu = sys.modules.get("eecosim.engine.slaves.fmu")   # not imported: no FMU ran
    if fmu is not None and fmu.fmus_loaded():
        from eecosim.engine.privatedirs import remove_all

        remove_all()   # the exit handlers that would remove them do not run after os._exit
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
