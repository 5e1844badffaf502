"""The compiled loop (eecosim.engine.kernel) fails, warns and ends a run exactly as the Python loop does: for
every fault of the fixture (an exception in doStep, a Discard, Warnings, NaN, inf, an Error logged), under Jacobi
and Gauss-Seidel, the same exception and message, the same meta.json outcome and the same rows on disk."""

from __future__ import annotations

import json
import shutil

import pytest

from eecosim.engine.run import run_system
from tests.faults.test_status import pair, rows


def _run(monkeypatch, tmp_path, fx, mode, algorithm, kernel: bool):
    monkeypatch.setenv("EECOSIM_KERNEL", "on" if kernel else "off")
    f, c = (tmp_path / f"{'k' if kernel else 'p'}_{n}.fmu" for n in ("Faulty", "Counter"))
    shutil.copy(fx[0], f)   # fresh files: a Fatal blocks the FMU file for the rest of the process
    shutil.copy(fx[1], c)
    out = tmp_path / f"run_{'k' if kernel else 'p'}"
    err = None
    try:
        run_system(pair(f, c, mode=mode, algorithm=algorithm), out_dir=out)
    except Exception as exc:          # noqa: BLE001 - compared below
        err = (type(exc).__name__, str(exc).replace(str(f), "F").replace(str(c), "C"))
    meta = json.loads((out / "meta.json").read_text())
    keep = {k: meta[k] for k in ("status", "steps", "rows", "last_time", "retries")}
    keep["warnings"] = {k: v for k, v in meta["warnings"].items() if k != "kept"}
    keep["warnings"] = json.loads(json.dumps(keep["warnings"]).replace(str(f), "F").replace(str(c), "C"))
    return err, keep, rows(out), {"kind": meta["loop"]["kind"],
                                  "fallbacks": [f["reason"] for f in meta["fallbacks"] if f["where"] == "loop"]}


@pytest.fixture
def fx(fault_fmu):
    return fault_fmu("faulty"), fault_fmu("counter")


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("mode", [0, 1, 2, 3, 4, 5, 7])
def test_the_kernel_fails_and_warns_as_the_python_loop(monkeypatch, tmp_path, fx, mode, algorithm):
    err_k, meta_k, rows_k, loop_k = _run(monkeypatch, tmp_path, fx, mode, algorithm, True)
    err_p, meta_p, rows_p, loop_p = _run(monkeypatch, tmp_path, fx, mode, algorithm, False)
    assert loop_k == {"kind": "kernel", "fallbacks": []} and loop_p["kind"] == "python"
    assert err_k == err_p
    assert meta_k == meta_p
    assert rows_k == rows_p and len(rows_k) > 30
