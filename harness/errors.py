"""The master's error types: a small hierarchy, every message naming what is at fault.

Messages name, where they apply, the FMU file, the instance, the FMI function, the variable, the simulation time
and step, and carry the FMU's last log lines (``log_tail``).
"""

from __future__ import annotations


class CosimError(Exception):
    """Base of every error the harness raises on purpose."""


class SystemFileError(CosimError):
    """The system description (TOML or SSP) is malformed or inconsistent; the message names file and entry."""


class StepSizeError(SystemFileError):
    """A step size, stop time or recording interval does not divide evenly; the message says what would."""


class ConnectionSpecError(SystemFileError):
    """A connection names a component or variable that does not exist, or has the wrong causality/type."""


class FmuLoadError(CosimError):
    """An FMU archive cannot be read, extracted or instantiated."""


class UnsupportedFmu(FmuLoadError):
    """The FMU is of a kind the harness does not run (not FMI 2.0/3.0 co-simulation, or lacks a capability)."""


class StateError(CosimError):
    """A component cannot get/set its state although the requested mode needs it (adaptive stepping)."""


class FmuCallError(CosimError):
    """An FMI function returned Error/Discard (or raised); attributes name the call and its context."""

    def __init__(self, message: str, *, fmu: str = "", instance: str = "", function: str = "",
                 variable: str | None = None, time: float | None = None, step: float | None = None,
                 status: str | None = None, log_tail: list[str] | None = None):
        self.fmu, self.instance, self.function, self.variable = fmu, instance, function, variable
        self.time, self.step, self.status = time, step, status
        self.log_tail = list(log_tail or [])
        parts = [message]
        ctx = [f"instance {instance!r}" if instance else "", f"FMU {fmu}" if fmu else "",
               f"{function}" if function else "", f"variable {variable!r}" if variable else "",
               f"t = {time:.9g} s" if time is not None else "", f"step {step:.6g} s" if step is not None else "",
               f"status {status}" if status else ""]
        ctx = [c for c in ctx if c]
        if ctx:
            parts.append("(" + ", ".join(ctx) + ")")
        if self.log_tail:
            parts.append("; FMU log: " + " | ".join(self.log_tail[-3:]))
        super().__init__(" ".join(parts))


class FmuStepError(FmuCallError):
    """fmi2DoStep (or fmi3DoStep) failed with Error or Discard."""


class FmuFatalError(FmuCallError):
    """The FMU returned Fatal; nothing more is called on it."""


class NonFiniteValue(CosimError):
    """An output or input became NaN or infinite; the message names component, variable and time."""
