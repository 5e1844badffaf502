"""Build the fixture FMUs of tests/fmitypes from their C sources, the way tests/vendor builds its robots.

``build(name, out_dir) -> Path`` compiles ``<source>.c`` against fmpy's FMI headers into
``binaries/<platform>/<name>.so`` and zips it with ``<name>.xml`` (as modelDescription.xml) and the sources into
``out_dir/<name>.fmu``. An FMU without a C source (Scheduled3) is its modelDescription.xml alone.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

from tests.vendor.build import BuildError, fmi_headers, platform_dir

HERE = Path(__file__).parent

# FMU name -> (C source or None, FMI major version)
FMUS = {
    "AllTypes3": ("all_types3.c", 3),
    "Events3": ("events3.c", 3),
    "Strings2": ("strings2.c", 2),
    "Scheduled3": (None, 3),
}
VENDOR = HERE.parent / "vendor"     # fmi3_unsupported.h: the FMI 3.0 functions a fixture does not provide
HEADERS = {3: (HERE / "fmi3_base.h", VENDOR / "fmi3_unsupported.h"), 2: ()}


def build(name: str, out_dir: str | Path) -> Path:
    source, fmi = FMUS[name]
    out_dir = Path(out_dir)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(HERE / f"{name}.xml", "modelDescription.xml")
        if source is None:
            return fmu
        work = out_dir / f"{name}.build"
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        so = work / f"{name}.so"
        cmd = [os.environ.get("CC", "gcc"), "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror",
               "-Wno-unused-function", "-Wno-unused-parameter", f"-I{fmi_headers()}", f"-I{HERE}", f"-I{VENDOR}", "-o", str(so),
               str(HERE / source), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            shutil.rmtree(work, ignore_errors=True)
            raise BuildError(f"compiling {source} failed ({' '.join(cmd)}):\n{proc.stderr}")
        z.write(so, f"binaries/{platform_dir(fmi)}/{name}.so")
        for f in (HERE / source, *HEADERS[fmi]):
            z.write(f, f"sources/{f.name}")
        shutil.rmtree(work, ignore_errors=True)
    return fmu


def build_all(out_dir: str | Path) -> dict[str, Path]:
    return {name: build(name, out_dir) for name in FMUS}
