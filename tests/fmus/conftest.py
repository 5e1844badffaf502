"""Fixtures of the FMU tests: the FMUs are built once per session into a temporary folder."""

from __future__ import annotations

import shutil

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

from eecosim.fmus.build import build_all


@pytest.fixture(scope="session")
def built(run_shared_dir):
    """(out_dir, manifest) of a fresh build: this test run's own folder, built once by the first process that
    needs it (the xdist workers share it, as tests/native does: the build locks its folder and reuses what is
    fresh)."""
    out = run_shared_dir("pythonfmu_fmus")
    return out, build_all(out)


@pytest.fixture(scope="session")
def fmu_paths(built):
    out, manifest = built
    return {name: out / e["file"] for name, e in manifest["fmus"].items()}


class Slave:
    """An FMU instance driven by hand through fmpy's FMU2Slave, recording every logged message.

    ``messages`` holds (status, category, text) tuples; ``vr`` maps variable names to value references;
    ``in_initialization`` is called with the Slave in Initialization Mode, after the start values."""

    def __init__(self, path, start_values=None, start_time=0.0, stop_time=None, logging_on=True,
                 in_initialization=None):
        self.md = read_model_description(str(path))
        self.unzipdir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages = []

        def log(env, instance, status, category, message):
            self.messages.append((status, (category or b"").decode(), message.decode()))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(log)
        self._cb.allocateMemory = defaultCallbacks.allocateMemory
        self._cb.freeMemory = defaultCallbacks.freeMemory
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="test")
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        for name, value in (start_values or {}).items():
            self.set(name, value)
        if in_initialization is not None:
            in_initialization(self)
        self.fmu.exitInitializationMode()

    def set(self, name, value):
        t = self.types[name]
        if t == "Real":
            self.fmu.setReal([self.vr[name]], [float(value)])
        elif t == "Boolean":
            self.fmu.setBoolean([self.vr[name]], [bool(value)])
        else:
            self.fmu.setInteger([self.vr[name]], [int(value)])

    def get(self, *names):
        out = []
        for n in names:
            t = self.types[n]
            if t == "Real":
                out.append(self.fmu.getReal([self.vr[n]])[0])
            elif t == "Boolean":
                out.append(bool(self.fmu.getBoolean([self.vr[n]])[0]))
            else:
                out.append(self.fmu.getInteger([self.vr[n]])[0])
        return out

    def errors(self):
        return [m for s, c, m in self.messages if s == 3]

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


@pytest.fixture
def slave(fmu_paths):
    """slave(name, **kw) -> Slave, freed after the test."""
    made = []

    def make(name, **kw):
        s = Slave(fmu_paths[name], **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()
