"""The property tests at many times the suite's volume (issue 22): the hypothesis tests of the native physics against
their Python twins (tests/native/test_physics_diff.py, test_arm_diff.py) and the loaders' fuzzing
(tests/faults/test_fuzz.py), run by pytest with ``EECOSIM_TEST_VOLUME`` (tests/volume.py) set::

    python benchmarks/properties.py                     # 20 x the suite's examples, every property test
    python benchmarks/properties.py --volume 50 -n 2    # 50 x, on two xdist workers
    python benchmarks/properties.py --volume 10 tests/native/test_physics_diff.py -k random_drive

Prints pytest's summary and the CPU seconds it took (this process's children); the exit code is pytest's. Any
failure is a real finding: pin its input down as an ``@example`` of the test (or a regression test) before fixing.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ("tests/native/test_physics_diff.py", "tests/native/test_arm_diff.py", "tests/faults/test_fuzz.py")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--volume", type=float, default=20.0, help="EECOSIM_TEST_VOLUME (default 20)")
    args, rest = ap.parse_known_args(argv)
    if not args.volume > 0:
        ap.error(f"--volume: expected a number > 0 but was {args.volume}")
    paths = [a for a in rest if not a.startswith("-") and (ROOT / a.split("::")[0]).exists()]
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *rest, *([] if paths else TESTS)]
    env = dict(os.environ, EECOSIM_TEST_VOLUME=repr(args.volume))
    env.pop("FUZZ_EXAMPLES", None)
    print(f"EECOSIM_TEST_VOLUME={args.volume!r} {' '.join(cmd[1:])}", flush=True)
    r = subprocess.run(cmd, cwd=ROOT, env=env)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"volume {args.volume:g}: pytest exit {r.returncode}, {c.ru_utime + c.ru_stime:.0f} CPU s")
    return r.returncode


if __name__ == "__main__":
    sys.exit(main())
