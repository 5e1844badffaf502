"""Random FMI call sequences on a native FMU (several instances, states passed between them, NaN / inf / negative
arguments, unknown value references); run as a subprocess by the tests, so a crash kills only this process.
Prints a JSON object: the count of each returned status (and per call) and of the calls fmpy refused itself.

Usage: python fuzz_calls.py FMU UNZIP_DIR SEED CALLS (with the repository root on PYTHONPATH)
"""

from __future__ import annotations

import collections
import json
import math
import random
import sys

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


def main(path: str, unzip: str, seed: str, calls: str) -> int:
    rng = random.Random(int(seed))
    md = read_model_description(path)
    fmi = 3 if md.fmiVersion.startswith("3") else 2
    by_type = collections.defaultdict(list)
    for v in md.modelVariables:
        by_type[v.type].append(v.valueReference)
    real_vrs = by_type["Real"] + by_type["Float64"]
    int_vrs = by_type["Integer"] + by_type["Int32"]
    bool_vrs = by_type["Boolean"]
    counts = collections.Counter()
    instances, states, blobs = [], [], []
    t_next = {}

    def new():
        cls = FMU2Slave if fmi == 2 else FMU3Slave
        s = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=f"fuzz{len(instances)}")
        if fmi == 2:
            from tests.native.cosim import _callbacks2

            s.instantiate(callbacks=_callbacks2([]))
        else:
            s.instantiate(logMessage=lambda *a: None, earlyReturnAllowed=rng.random() < 0.5,
                          eventModeUsed=rng.random() < 0.3)
        instances.append(s)
        t_next[id(s)] = 0.0
        return s

    def value():
        return rng.choice([0.0, 1.0, -1.0, 0.05, 1e-3, 1e9, -1e9, math.nan, math.inf, -math.inf, 1e-300,
                           rng.uniform(-1, 1)])

    def vr(pool):
        return rng.choice(pool + [99999, len(md.modelVariables) + 5]) if pool else 99999

    R, I = ("Real", "Integer") if fmi == 2 else ("Float64", "Int32")

    actions = {
        "setup": lambda s: s.setupExperiment(startTime=0.0, stopTime=rng.choice([None, 1.0, 1.45]))
        if fmi == 2 else s.enterInitializationMode(startTime=0.0, stopTime=rng.choice([None, 1.0, 1.45])),
        "enter": lambda s: s.enterInitializationMode() if fmi == 2 else s.enterInitializationMode(startTime=0.0),
        "exit": lambda s: s.exitInitializationMode(),
        "step": lambda s: _step(s),
        "get real": lambda s: getattr(s, f"get{R}")([vr(real_vrs) for _ in range(rng.randint(1, 4))]),
        "set real": lambda s: getattr(s, f"set{R}")([vr(real_vrs)], [value()]),
        "get int": lambda s: getattr(s, f"get{I}")([vr(int_vrs)]),
        "set int": lambda s: getattr(s, f"set{I}")([vr(int_vrs)], [rng.choice([0, 1, 2, -5, 2**31 - 1])]),
        "get bool": lambda s: s.getBoolean([vr(bool_vrs)]),
        "set bool": lambda s: s.setBoolean([vr(bool_vrs)], [rng.random() < 0.5]),
        "get state": lambda s: states.append(s.getFMUState()),
        "set state": lambda s: s.setFMUState(rng.choice(states)) if states else None,
        "serialize": lambda s: blobs.append(s.serializeFMUState(rng.choice(states))) if states else None,
        "deserialize": lambda s: states.append(s.deserializeFMUState(_mangle(rng.choice(blobs)))) if blobs else None,
        "reset": lambda s: s.reset(),
        "terminate": lambda s: s.terminate(),
        "event": lambda s: s.enterEventMode() if fmi == 3 else None,
        "stepmode": lambda s: s.enterStepMode() if fmi == 3 else None,
        "update": lambda s: s.updateDiscreteStates() if fmi == 3 else None,
    }

    def _mangle(blob: bytes) -> bytes:
        r = rng.random()
        if r < 0.6:
            return blob
        if r < 0.8:
            b = bytearray(blob)
            b[rng.randrange(len(b))] ^= 0xFF
            return bytes(b)
        return blob[:rng.randrange(len(blob))]

    def _step(s):
        t = t_next[id(s)]
        if rng.random() < 0.9:
            h = rng.choice([1e-3, 1e-3, 5e-4, 2e-3, 1e-6])
        else:
            t = rng.choice([t + 1e-3, -1.0, math.nan])
            h = rng.choice([0.0, -1e-3, math.nan, math.inf, 1e-12, 0.1, 5.0])
        if fmi == 2:
            s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t_next[id(s)] = t + h
        else:
            _, _, early, last = s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t_next[id(s)] = last if early else t + h

    # mostly the call that moves the instance on (so the sequences get deep into stepping), sometimes any call
    phase = {}

    def sensible(s) -> str:
        ph = phase.get(id(s), "instantiated")
        if ph == "instantiated":
            return rng.choice(["setup", "enter", "set real", "set bool"]) if fmi == 2 else "setup"
        if ph == "initialization":
            return rng.choice(["exit", "set real", "get real"])
        if ph == "step":
            return rng.choice(["step"] * 8 + ["get real", "get bool", "get int", "get state", "set real"])
        return rng.choice(["reset", "set state"])

    def advance(s, name: str, ok: bool) -> None:
        ph = phase.get(id(s), "instantiated")
        if not ok:
            phase[id(s)] = "error" if name not in ("set state", "deserialize") else ph
            return
        nxt = {"reset": "instantiated", "exit": "step", "terminate": "terminated"}.get(name)
        if name == "enter" or (name == "setup" and fmi == 3):
            nxt = "initialization"
        if name == "exit" and fmi == 3 and getattr(s, "_event_mode", False):
            nxt = "step"
        if name == "set state":
            nxt = "step" if t_next[id(s)] >= 0 else ph   # approximately: states are saved mostly while stepping
        if nxt:
            phase[id(s)] = nxt
            if nxt == "instantiated":
                t_next[id(s)] = 0.0

    new()
    names = list(actions)
    for _ in range(int(calls)):
        if rng.random() < 0.01 and len(instances) < 6:
            new()
        s = rng.choice(instances)
        name = sensible(s) if rng.random() < 0.8 else rng.choice(names)
        try:
            actions[name](s)
            key = "status 0"
        except Exception as exc:  # noqa: BLE001 - counted
            st = getattr(exc, "status", None)
            key = f"status {st}" if st is not None else f"python {type(exc).__name__}"
        counts[key] += 1
        counts[f"{name}: {key}"] += 1
        advance(s, name, key == "status 0")
    for s in instances:
        s.freeInstance()
    print("\n" + json.dumps(dict(counts)))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
