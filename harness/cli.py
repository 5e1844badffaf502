"""The ``eecosim`` command line.

    eecosim reference NAME [--json] [--set NAME=VALUE ...] [--out DIR] [--reading worst_case|sampled]
    eecosim build-fmus [...]

Errors exit with status 2 and one line on stderr; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time


class UsageError(Exception):
    """Bad command-line input; the message names the argument."""


def _parse_sets(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise UsageError(f"--set expects NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise UsageError(f"--set {name}: value {value!r} is not a number") from None
    return out


def cmd_reference(args) -> int:
    from models.reference import run_scenario
    from models.scenarios import scenario

    from .metrics import compute_metrics, format_table

    sc = scenario(args.scenario, **_parse_sets(args.set))
    wall = time.perf_counter()
    res = run_scenario(sc, reading=args.reading)
    df = res.to_pandas()
    m = compute_metrics(df, C2=sc.params.C2)
    wall = time.perf_counter() - wall
    if args.out:
        from .plotting import plot_collision
        from .results import write_run

        meta = {"kind": "reference", "scenario": sc.name, "description": sc.description,
                "configuration": sc.configuration, "controller": args.reading, "stop_time": sc.stop_time,
                "t_hit_nominal": sc.t_hit, "params": sc.params.as_dict(), "solver": res.stats,
                "events": res.events, "wall_time_s": wall}
        paths = write_run(args.out, df, m, meta)
        png = plot_collision(df, m, f"{args.out}/{sc.name}.png",
                             title=f"{sc.name}: {sc.description} - monolithic reference")
        if not args.json:
            print(f"wrote {paths['timeseries']}, {paths['metrics']}, {paths['meta']}, {png}")
    if args.json:
        print(json.dumps(m))
    else:
        print(f"{sc.name}: {sc.description} (reference solver, {wall:.2f} s)")
        print(format_table(m))
    return 0


def cmd_build_fmus(args) -> int:
    from fmus import build

    return int(build.main(args.rest) or 0)


def build_parser() -> argparse.ArgumentParser:
    from models.scenarios import SCENARIO_NAMES

    ap = argparse.ArgumentParser(prog="eecosim", description="FMI co-simulation of a robot with a bi-stable "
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
    b = sub.add_parser("build-fmus", help="build the .fmu files (see fmus/README.md)", add_help=False)
    b.add_argument("rest", nargs=argparse.REMAINDER)
    b.set_defaults(func=cmd_build_fmus)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except KeyboardInterrupt:
        print("eecosim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # one clear line unless --debug
        if debug:
            raise
        print(f"eecosim: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
