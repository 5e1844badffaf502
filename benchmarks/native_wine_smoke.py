"""Windows smoke run of the native FMUs under wine: the win64 binaries (mingw-w64 cross build) co-simulated by the
C host of the tests (tests/native/host/cosim_host.c, cross-built too) against the Linux binaries in the fmpy loop.

    python benchmarks/native_wine_smoke.py [--scenarios fig5,fig4,...,fig5@panda] [--out-dir DIR]

``NAME@panda``: scenario NAME with the n-joint RobotArm FMU as its robot, the Franka Panda's 7 joints at its contact
pose (tests/panda_arm.py), instead of the Robot FMU.

Needs x86_64-w64-mingw32-gcc and wine (Debian: apt-get install gcc-mingw-w64-x86-64 wine64; wine64 may live in
/usr/lib/wine). Prints, per scenario, whether every recorded output of the Windows run is bit-identical to the
Linux run at every communication point, or the largest relative difference. A benchmark script, not a test: CI has
no wine. Exit status 0 when all runs are bit-identical, 1 otherwise, 2 when a tool is missing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from eecosim.fmus.native.build import build_native_fmus, fmi_headers  # noqa: E402
from tests import panda_arm  # noqa: E402
from tests.native import cosim  # noqa: E402


def _wine() -> str | None:
    for cand in ("wine64", "wine", "/usr/lib/wine/wine64"):
        p = shutil.which(cand) or (cand if os.path.isfile(cand) else None)
        if p:
            return p
    return None


def _win_path(p: Path) -> str:
    return "Z:" + str(p.resolve()).replace("/", "\\")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", default="fig5,fig4,fig6,fig12,prototype,fig5@panda,fig4@panda")
    ap.add_argument("--out-dir", default=None, help="where the native FMUs are (built if stale); default a temp dir")
    args = ap.parse_args(argv)
    mingw, wine = shutil.which("x86_64-w64-mingw32-gcc"), _wine()
    if not mingw or not wine:
        print(f"missing: {'x86_64-w64-mingw32-gcc ' if not mingw else ''}{'wine' if not wine else ''}")
        return 2
    with tempfile.TemporaryDirectory(prefix="eecosim_wine_") as tmp:
        tmp = Path(tmp)
        out = Path(args.out_dir) if args.out_dir else tmp / "fmus"
        manifest = build_native_fmus(out, targets=("linux64", "win64"))
        fmus = {i: out / e["file"] for i, e in manifest["fmus"].items()}
        exe = tmp / "cosim_host.exe"
        subprocess.run([mingw, "-std=c99", "-O2", "-D__USE_MINGW_ANSI_STDIO=1", f"-I{fmi_headers()}", "-o", str(exe),
                        str(ROOT / "tests" / "native" / "host" / "cosim_host.c")], check=True)
        ok = True
        for label in args.scenarios.split(","):
            name, _, arm = label.partition("@")
            if arm not in ("", "panda"):
                print(f"{label}: unknown arm {arm!r} (panda)")
                return 2
            ee = f"{'RigidEndEffector' if name == 'fig4' else 'BistableEndEffector'}_native_fmi2"
            rb = "RobotArm_native_fmi2" if arm else "Robot_native_fmi2"
            robot_params = panda_arm.parameters() if arm else None
            dll = {}
            for ident in (ee, rb):
                d = tmp / ident
                with zipfile.ZipFile(fmus[ident]) as z:
                    z.extractall(d)
                dll[ident] = d / "binaries" / "win64" / f"{ident}.dll"
            text, cols = cosim.host_config(fmus[ee], fmus[rb], _win_path(dll[ee]), _win_path(dll[rb]), name,
                                           robot_params=robot_params)
            cfg = tmp / f"{label}.cfg"
            cfg.write_text(text)
            p = subprocess.run([wine, str(exe), _win_path(cfg)], capture_output=True, text=True, timeout=600,
                               env={**os.environ, "WINEDEBUG": "-all"})
            if p.returncode:
                print(f"{label}: the Windows run failed ({p.returncode}): {p.stderr[-2000:]}")
                ok = False
                continue
            rows = cosim.parse_host_csv(p.stdout.replace("\r", ""))
            ref_cols, ref = cosim.run(fmus[ee], fmus[rb], name, robot_params=robot_params)
            assert ref_cols == cols
            same = rows.shape == ref.shape and bool((rows.view(np.uint64) == ref.view(np.uint64)).all())
            if same:
                print(f"{label}: win64 under wine bit-identical to linux64 ({rows.shape[0]} points x "
                      f"{rows.shape[1] - 1} outputs)")
            else:
                ok = False
                n = min(len(rows), len(ref))
                with np.errstate(all="ignore"):
                    rel = np.abs(rows[:n] - ref[:n]) / np.maximum(np.abs(ref[:n]), 1e-300)
                j = int(np.nanargmax(np.nanmax(rel, axis=0)))
                diff = rows[:n].view(np.uint64) != ref[:n].view(np.uint64)
                i0, j0 = np.argwhere(diff)[0]
                print(f"{label}: differs from t = {float(ref[i0, 0])!r} s ({cols[j0]} first), {int(diff.sum())} values; largest "
                      f"relative difference {np.nanmax(rel):.3g} (in {cols[j]})")
        return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
