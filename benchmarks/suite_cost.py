"""What the test suite costs in CPU seconds, per test and per file, independent of the machine's load.

    python benchmarks/suite_cost.py [--top 30] [--json FILE] [pytest args...]

Runs the suite (or the given pytest arguments) with a plugin that records each test's CPU time (setup, call and
teardown; the process and the children it waited for; session fixtures count towards the first test that needs
them) and prints the most expensive tests and files and the total. The README's target (the suite under 5 minutes
on 2 cores with another CPU-bound process beside it) needs a total well under 2 cores x 300 s x 2/3 = 400 s.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--top", type=int, default=30)
    ap.add_argument("--json", help="also write every test's CPU and wall seconds to this file")
    args, rest = ap.parse_known_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        stem = os.path.join(tmp, "cost")
        env = dict(os.environ, EECOSIM_SUITE_COST=stem,
                   PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "_suite_cost", *rest], cwd=HERE.parent, env=env)
        costs: dict[str, float] = {}
        walls: dict[str, float] = {}
        for f in glob.glob(stem + ".*.json"):
            data = json.loads(Path(f).read_text())
            costs.update(data["cpu"])
            walls.update(data["wall"])
    files, functions = defaultdict(float), defaultdict(float)
    for k, v in costs.items():
        files[k.split("::")[0]] += v
        functions[k.split("[")[0]] += v
    if args.json:
        Path(args.json).write_text(json.dumps({"cpu": costs, "wall": walls}, indent=1, sort_keys=True) + "\n")
    print(f"\n{len(costs)} tests, {sum(costs.values()):.0f} CPU s in all (pytest exit {r.returncode})")
    print(f"\nslowest {args.top} tests [CPU s]:")
    for k, v in sorted(costs.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{v:8.2f}  {k}")
    print(f"\nslowest {args.top} test functions, their parameters together [CPU s]:")
    for k, v in sorted(functions.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{v:8.2f}  {k}")
    waits = {k: walls[k] - costs[k] for k in costs if k in walls}
    print(f"\nwaiting: {sum(max(v, 0) for v in waits.values()):.0f} s of wall time in all beyond the tests' CPU "
          f"time; the {args.top} tests that wait longest [wall - CPU s]:")
    for k, v in sorted(waits.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{v:8.2f}  {k}")
    print(f"\nslowest {args.top} files [CPU s]:")
    for k, v in sorted(files.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{v:8.2f}  {k}")
    return r.returncode


if __name__ == "__main__":
    sys.exit(main())
