"""Every FMI call in every life-cycle state on a native FMU; run as a subprocess by the tests (a crash would kill
only this process). Prints a JSON object {"<state> <call>": status}; status is the FMI status returned, or
"python: ..." when fmpy itself refused the call before reaching the FMU.

Call names are version-neutral ("get real valid" is fmi2GetReal / fmi3GetFloat64 of valid value references).

Usage: python call_matrix.py FMU UNZIP_DIR (with the repository root on PYTHONPATH)
"""

from __future__ import annotations

import json
import math
import sys

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

STATES = ("instantiated", "initialization", "step", "terminated", "error")


def main(path: str, unzip: str) -> int:
    md = read_model_description(path)
    fmi = 3 if md.fmiVersion.startswith("3") else 2
    by = {v.name: v for v in md.modelVariables}
    real = [v for v in md.modelVariables if v.type in ("Real", "Float64") and v.causality != "independent"]
    par = next(v.valueReference for v in real if v.causality == "parameter")
    inp = next(v.valueReference for v in real if v.causality == "input")
    out = next(v.valueReference for v in real if v.causality == "output")
    ints = [v.valueReference for v in md.modelVariables if v.type in ("Integer", "Int32")]
    bools = [v.valueReference for v in md.modelVariables if v.type == "Boolean"]
    del by
    R = "Real" if fmi == 2 else "Float64"
    I = "Integer" if fmi == 2 else "Int32"

    # the library loaded once (fmpy's FMU?Slave binds every API function of it); each case on a fresh instance
    cls = FMU2Slave if fmi == 2 else FMU3Slave
    lib = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="matrix")

    def new():
        s = lib
        if fmi == 2:
            from tests.native.cosim import _callbacks2

            s.instantiate(callbacks=_callbacks2([]))
        else:
            s.instantiate(logMessage=lambda *a: None)
        return s

    def drive(s, state):
        if state == "instantiated":
            return
        if fmi == 2:
            s.setupExperiment(startTime=0.0, stopTime=1.0)
            s.enterInitializationMode()
        else:
            s.enterInitializationMode(startTime=0.0, stopTime=1.0)
        if state == "initialization":
            return
        s.exitInitializationMode()
        s.doStep(0.0, 1e-3)
        if state == "terminated":
            s.terminate()
        elif state == "error":
            try:
                s.doStep(1e-3, -1.0)
            except Exception:
                pass

    calls = {
        "get real valid": lambda s: getattr(s, f"get{R}")([out, par]),
        "get real bad vr": lambda s: getattr(s, f"get{R}")([99999]),
        "get integer": lambda s: getattr(s, f"get{I}")(ints[:1] or [0]),
        "getBoolean": lambda s: s.getBoolean(bools[:1] or [0]),
        "set real parameter": lambda s: getattr(s, f"set{R}")([par], [1.0]),
        "set real parameter NaN": lambda s: getattr(s, f"set{R}")([par], [math.nan]),
        "set real input": lambda s: getattr(s, f"set{R}")([inp], [0.0]),
        "set real output": lambda s: getattr(s, f"set{R}")([out], [0.0]),
        "set integer wrong type": lambda s: getattr(s, f"set{I}")([out], [1]),
        "setBoolean": lambda s: s.setBoolean(bools[:1] or [0], [False]),
        "doStep": lambda s: s.doStep(1e-3, 1e-3),
        "terminate": lambda s: s.terminate(),
        "reset": lambda s: s.reset(),
        "enterInitializationMode": (lambda s: s.enterInitializationMode()) if fmi == 2 else
        (lambda s: s.enterInitializationMode(startTime=0.0)),
        "exitInitializationMode": lambda s: s.exitInitializationMode(),
        "FMU state get/set/free": lambda s: _state_roundtrip(s),
        "FMU state serialize": lambda s: s.deserializeFMUState(s.serializeFMUState(s.getFMUState())),
        "setDebugLogging": lambda s: s.setDebugLogging(True, ["logAll"]),
        "setDebugLogging bad category": lambda s: s.setDebugLogging(True, ["nonsense"]),
        "getString": lambda s: s.getString([0]),
    }
    if fmi == 2:
        calls.update({
            "setupExperiment": lambda s: s.setupExperiment(startTime=0.0),
            "getRealStatus": lambda s: s.getRealStatus(2),        # fmi2LastSuccessfulTime
            "getBooleanStatus": lambda s: s.getBooleanStatus(3),  # fmi2Terminated
            "cancelStep": lambda s: s.cancelStep(),
            "setRealInputDerivatives": lambda s: s.setRealInputDerivatives([inp], [1], [0.0]),
        })
    else:
        calls.update({
            "getFloat32": lambda s: s.getFloat32([out]), "setFloat32": lambda s: s.setFloat32([inp], [0.0]),
            "getInt8": lambda s: s.getInt8([0]), "getUInt64": lambda s: s.getUInt64([0]),
            "enterEventMode": lambda s: s.enterEventMode(), "enterStepMode": lambda s: s.enterStepMode(),
            "enterConfigurationMode": lambda s: s.enterConfigurationMode(),
            "exitConfigurationMode": lambda s: s.exitConfigurationMode(),
            "updateDiscreteStates": lambda s: s.updateDiscreteStates(),
        })
    result = {}
    for state in STATES:
        for name, call in calls.items():
            s = new()
            try:
                drive(s, state)
                try:
                    call(s)
                    status = 0
                except Exception as exc:
                    status = getattr(exc, "status", None)
                    if status is None:
                        status = f"python: {type(exc).__name__}: {exc}"
                result[f"{state} {name}"] = status
            finally:
                (s.fmi2FreeInstance if fmi == 2 else s.fmi3FreeInstance)(s.component)   # the library stays loaded
    lib.freeLibrary()
    print("\n" + json.dumps(result))   # the last line
    return 0


def _state_roundtrip(s):
    st = s.getFMUState()
    s.setFMUState(st)
    s.freeFMUState(st)


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
