"""A plain Gauss-Seidel co-simulation of robot and end-effector with fmpy, for the native FMU tests.

Coupling as harness/systems/<scenario>.toml and as the harness' master does it: the end-effector steps first with
the robot's x_r, v_r, a_r at the step start; the robot then steps with the end-effector's F_robot_avg, sensor and
t_sensor at the step end; communication point k is (k * step_ticks) / 1e9 (integer nanosecond ticks).
Parameters are read from the scenario's toml file (with end-effector overrides, :func:`scenario`). Works with FMI 2.0 (pythonfmu or native) and FMI 3.0 FMUs.

``interface=True``: the interface-model coupling (RobotIfm / BistableEndEffectorIfm, ``coupling = "interface"``
as harness/engine/interface.py wires it): the end-effector also gets the robot's ``ifm_*`` outputs at the step
start, the robot the end-effector's ``ifm_dx``, ``ifm_dv``, ``ifm_valid`` at the step end. ``step`` overrides the
system file's communication step [s].
"""

from __future__ import annotations

import shutil
try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

ROOT = Path(__file__).resolve().parents[2]
TICKS = 1_000_000_000   # the harness' time base: communication points are integer nanoseconds / 1e9
SYSTEMS = ROOT / "harness" / "systems"


def scenario(name: str) -> dict:
    """The system file of scenario ``name``; ``"fig5+obstacle=1,k_o=75000.0"`` overrides end-effector parameters
    (a body-region obstacle on the fig5 system)."""
    base, _, over = name.partition("+")
    sc = tomllib.loads((SYSTEMS / f"{base}.toml").read_text())
    for item in filter(None, over.split(",")):
        key, _, value = item.partition("=")
        sc["components"]["ee"]["parameters"][key] = int(value) if key == "obstacle" else float(value)
    return sc


def _callbacks2(messages: list):
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    def log2(env, name, status, category, message):
        messages.append((status, message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(log2)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


class Fmu:
    """One instance of an FMU with name-based get/set (fmpy low level)."""

    def __init__(self, path, instance: str, early_return: bool = False, unzip: str | None = None,
                 messages: list | None = None, logging_on: bool = False, event_mode: bool = False):
        """``messages``: a list that receives (status, message) of every log message."""
        self.md = read_model_description(str(path))
        self.messages = messages if messages is not None else []
        self.fmi = 3 if self.md.fmiVersion.startswith("3") else 2
        self._owned_dir = unzip is None
        self.dir = unzip or extract(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self._plans: dict = {}
        kw = dict(guid=self.md.guid, unzipDirectory=self.dir,
                  modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance)
        if self.fmi == 2:
            self.s = FMU2Slave(**kw)
            self.s.instantiate(loggingOn=logging_on, callbacks=_callbacks2(self.messages))
        else:
            self.s = FMU3Slave(**kw)
            msgs = self.messages

            def log3(env, status, category, message):
                msgs.append((status, message.decode()))

            self.s.instantiate(loggingOn=logging_on, earlyReturnAllowed=early_return, eventModeUsed=event_mode,
                               logMessage=log3)
        self.event_mode = event_mode
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]

    def init(self, params: dict, start: float = 0.0, stop: float | None = None) -> None:
        if self.fmi == 2:
            self.s.setupExperiment(startTime=start, stopTime=stop)
            self.s.enterInitializationMode()
        else:
            self.s.enterInitializationMode(startTime=start, stopTime=stop)
        self.set(params)
        self.s.exitInitializationMode()
        if self.fmi == 3 and self.event_mode:      # FMI 3.0 with eventModeUsed: Event Mode first
            assert not self.s.updateDiscreteStates()[0]
            self.s.enterStepMode()

    def _plan(self, names: tuple) -> list:
        """[(kind, value references, positions in ``names``)]: one fmi?Get/Set call per type for a list of names
        (kind "real", "int" or "bool"), in the order of the names within each type."""
        plan = self._plans.get(names)
        if plan is None:
            groups: dict = {}
            for i, name in enumerate(names):
                v = self.vars[name]
                kind = "real" if v.type in ("Real", "Float64") else "int" if v.type in ("Integer", "Int32") else "bool"
                refs, where = groups.setdefault(kind, ([], []))
                refs.append(v.valueReference)
                where.append(i)
            plan = self._plans[names] = [(k, refs, where) for k, (refs, where) in groups.items()]
        return plan

    def set(self, values: dict) -> None:
        """Set the variables by name: one fmi?Set<Type> call per type (the values in the order given)."""
        names = tuple(values)
        xs = list(values.values())
        s, fmi2 = self.s, self.fmi == 2
        for kind, refs, where in self._plan(names):
            if kind == "real":
                (s.setReal if fmi2 else s.setFloat64)(refs, [float(xs[i]) for i in where])
            elif kind == "int":
                (s.setInteger if fmi2 else s.setInt32)(refs, [int(xs[i]) for i in where])
            else:
                s.setBoolean(refs, [bool(xs[i]) for i in where])

    def get(self, names) -> list:
        """The variables' values by name (floats; Booleans as 0.0 / 1.0): one fmi?Get<Type> call per type."""
        names = tuple(names)
        out = [0.0] * len(names)
        s, fmi2 = self.s, self.fmi == 2
        for kind, refs, where in self._plan(names):
            if kind == "real":
                got = (s.getReal if fmi2 else s.getFloat64)(refs)
            elif kind == "int":
                got = [float(x) for x in (s.getInteger if fmi2 else s.getInt32)(refs)]
            else:
                got = [float(bool(x)) for x in s.getBoolean(refs)]
            for i, x in zip(where, got):
                out[i] = x
        return out

    def step(self, t: float, h: float) -> float:
        """Step; returns the time reached (FMI 3.0 may return early)."""
        self.early = self.event = False
        if self.fmi == 2:
            self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            return t + h
        event, _, early, last = self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        self.early, self.event = bool(early), bool(event)
        return last if early else t + h

    def free(self) -> None:
        try:
            self.s.terminate()
        finally:
            self.free_after_error()

    def free_after_error(self) -> None:
        """Free without fmi?Terminate (not allowed in the error state); remove the folder this object extracted."""
        self.s.freeInstance()
        if self._owned_dir:
            if not (self.md.generationTool or "").startswith("PythonFMU"):   # never unload pythonfmu's binary
                self.s.freeLibrary()
            shutil.rmtree(self.dir, ignore_errors=True)


class System:
    """Robot and end-effector of scenario ``name`` coupled Gauss-Seidel (end-effector first)."""

    def __init__(self, ee_path, robot_path, name: str, early_return: bool = False, unzip_ee: str | None = None,
                 unzip_robot: str | None = None, suffix: str = "", interface: bool = False,
                 step: float | None = None, robot_params: dict | None = None):
        """``robot_params``: parameters of another robot FMU (the RobotArm's joints): the scenario's robot
        parameters that FMU has, then these."""
        sc = scenario(name)
        self.sysd = sc["system"]
        self.h_ticks = round((self.sysd["step"] if step is None else step) * TICKS)
        self.h = self.h_ticks / TICKS
        self.stop = self.sysd["stop_time"]
        self.n_steps = round(self.stop * TICKS) // self.h_ticks
        self.ee = Fmu(ee_path, "ee" + suffix, early_return=early_return, unzip=unzip_ee)
        self.robot = Fmu(robot_path, "robot" + suffix, unzip=unzip_robot)
        self.ee.init(sc["components"]["ee"]["parameters"], stop=self.stop)
        self.robot.init(robot_parameters(sc, self.robot.vars, robot_params), stop=self.stop)
        self.columns = ["time"] + [f"ee.{n}" for n in self.ee.outputs] + [f"robot.{n}" for n in self.robot.outputs]
        # interface model: robot -> ee and ee -> robot, the ifm_* variables by name
        self.to_ee = [n for n in self.robot.outputs if n.startswith("ifm_") and n in self.ee.vars] if interface \
            else []
        self.to_robot = [n for n in self.ee.outputs if n.startswith("ifm_") and n in self.robot.vars] if interface \
            else []
        assert not interface or (self.to_ee and self.to_robot), "no interface model on these FMUs"

    def t(self, k: int) -> float:
        """Communication point k as the harness computes it (integer nanosecond ticks / 1e9)."""
        return (k * self.h_ticks) / TICKS

    def row(self, t: float) -> list:
        return [t] + self.ee.get(self.ee.outputs) + self.robot.get(self.robot.outputs)

    def step(self, t: float, h: float) -> float:
        """One macro step from t over h; returns the time reached (< t + h after an early return of the
        end-effector, to which the robot is then stepped too)."""
        x_r, v_r, a_r = self.robot.get(["x_r", "v_r", "a_r"])
        self.ee.set({"x_r": x_r, "v_r": v_r, "a_r": a_r, **dict(zip(self.to_ee, self.robot.get(self.to_ee)))})
        reached = self.ee.step(t, h)
        F, sensor, t_sensor = self.ee.get(["F_robot_avg", "sensor", "t_sensor"])
        self.robot.set({"F_robot": F, "sensor": bool(sensor), "t_sensor": t_sensor,
                        **dict(zip(self.to_robot, self.ee.get(self.to_robot)))})
        self.robot.step(t, reached - t if self.ee.early else h)
        return reached

    def get_state(self):
        return self.ee.s.getFMUState(), self.robot.s.getFMUState()

    def set_state(self, state) -> None:
        self.ee.s.setFMUState(state[0])
        self.robot.s.setFMUState(state[1])

    def free(self) -> None:
        try:
            self.ee.free()
        finally:
            self.robot.free()


def run(ee_path, robot_path, name: str, stop_time: float | None = None, **kw) -> tuple[list[str], np.ndarray]:
    """Gauss-Seidel run of scenario ``name``; returns the column names (time, ee.*, robot.*) and the rows at every
    communication point (the initial one included)."""
    s = System(ee_path, robot_path, name, **kw)
    try:
        n = s.n_steps if stop_time is None else round(stop_time * TICKS) // s.h_ticks
        rows = [s.row(0.0)]
        for k in range(n):
            s.step(s.t(k), s.h)
            rows.append(s.row(s.t(k + 1)))
        return s.columns, np.array(rows)
    finally:
        s.free()


def run_early(ee_path, robot_path, name: str, **kw) -> tuple[list[str], np.ndarray, list[float]]:
    """Like :func:`run` with the FMI 3.0 end-effector created with earlyReturnAllowed: after an early return at
    t_e the robot is stepped to t_e too, a row is recorded at t_e, and the next step goes from t_e to the next grid
    point (on the grid the step is h). Returns the columns, the rows and the early-return times. The C host's
    ``early_return 1`` does the same."""
    s = System(ee_path, robot_path, name, early_return=True, **kw)
    try:
        rows, early = [s.row(0.0)], []
        t, k, on_grid = 0.0, 0, True
        while k < s.n_steps:
            target = s.t(k + 1)
            reached = s.step(t, s.h if on_grid else target - t)
            if s.ee.early:
                early.append(reached)
                rows.append(s.row(reached))
                t, on_grid = reached, False
            else:
                rows.append(s.row(target))
                t, k, on_grid = target, k + 1, True
        return s.columns, np.array(rows), early
    finally:
        s.free()


def robot_parameters(sc: dict, variables, extra: dict | None) -> dict:
    """The robot's parameters of scenario ``sc``: all of them, or with ``extra`` (another robot FMU's own) the
    ones among ``variables`` and then ``extra``."""
    params = sc["components"]["robot"]["parameters"]
    if extra is None:
        return params
    return {**{k: v for k, v in params.items() if k in variables}, **extra}


def host_config(ee_path, robot_path, ee_binary: str, robot_binary: str, name: str = "fig5",
                early_return: bool = False, robot_params: dict | None = None) -> tuple[str, list[str]]:
    """The configuration of tests/native/host/cosim_host.c for scenario ``name`` (FMI 2.0 or 3.0 FMUs; the
    binaries' paths as the host sees them) and the recorded columns (time first), in the order of :func:`run`;
    ``robot_params`` as for :class:`System`."""
    sc = scenario(name)
    mds = {"ee": read_model_description(str(ee_path)), "robot": read_model_description(str(robot_path))}
    vr = {c: {v.name: (v.valueReference, v.type) for v in md.modelVariables} for c, md in mds.items()}
    sc = {**sc, "components": {**sc["components"], "robot": {
        **sc["components"]["robot"], "parameters": robot_parameters(sc, vr["robot"], robot_params)}}}
    kinds = {"Real": "real", "Integer": "int", "Boolean": "bool", "Float64": "real", "Int32": "int"}
    fmi = 3 if mds["ee"].fmiVersion.startswith("3") else 2
    lines = [f"ee {ee_binary} {mds['ee'].guid}", f"robot {robot_binary} {mds['robot'].guid}",
             f"step {sc['system']['step']!r}", f"stop {sc['system']['stop_time']!r}", f"fmi {fmi}",
             f"early_return {1 if early_return else 0}"]
    for comp in ("ee", "robot"):
        for pname, value in sc["components"][comp]["parameters"].items():
            r, t = vr[comp][pname]
            lines.append(f"param {comp} {kinds[t]} {r} {float(value)!r}")
    for src, dst, s_var, d_var in (("robot", "ee", "x_r", "x_r"), ("robot", "ee", "v_r", "v_r"),
                                   ("robot", "ee", "a_r", "a_r"), ("ee", "robot", "F_robot_avg", "F_robot"),
                                   ("ee", "robot", "sensor", "sensor"), ("ee", "robot", "t_sensor", "t_sensor")):
        (rs, t), (rd, _) = vr[src][s_var], vr[dst][d_var]
        lines.append(f"connect {kinds[t]} {src} {rs} {dst} {rd}")
    cols = ["time"]
    for comp in ("ee", "robot"):
        for v in mds[comp].modelVariables:
            if v.causality == "output":
                lines.append(f"record {comp} {kinds[v.type]} {v.valueReference}")
                cols.append(f"{comp}.{v.name}")
    return "\n".join(lines) + "\n", cols


def parse_host_csv(text: str) -> np.ndarray:
    lines = text.strip().splitlines()
    if not lines or lines[0].split(",")[0] != "time":
        raise ValueError(f"not the host's CSV: {text[:200]!r}")
    return np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
