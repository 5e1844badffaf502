"""Slaves: what the master steps. The protocol and a mock (:mod:`.base`), co-simulation FMUs (:mod:`.fmu`, with
the FMI version adapters :mod:`.fmi2` and :mod:`.fmi3`), Model Exchange FMUs integrated here (:mod:`.me`), and
:func:`make_slave`, which picks the right one for an FMU file."""

from __future__ import annotations

from pathlib import Path

from eecosim.engine.loader import cache as fmu_cache
from eecosim.engine.loader import read_description
from eecosim.engine.slaves.base import Accessor, MockSlave, Slave, Variable
from eecosim.engine.slaves.fmu import STATUS, FmuSlave, Status, file_sha256, fmus_loaded
from eecosim.engine.slaves.isolated import IsolatedSlave

__all__ = ["Accessor", "FmuSlave", "IsolatedSlave", "MeSlave", "MockSlave", "STATUS", "Slave", "Status", "Variable",
           "file_sha256", "fmus_loaded", "make_slave"]


def __getattr__(name: str):
    if name == "MeSlave":     # imported on first use: it imports fmpy's Model Exchange class and NumPy
        from eecosim.engine.slaves.me import MeSlave

        return MeSlave
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_slave(path: str | Path, name: str, isolation=None, *, cache: bool = False) -> Slave:
    """The slave for the FMU at ``path``: :class:`FmuSlave` for co-simulation FMUs (FMI 2.0/3.0), else
    :class:`MeSlave` for FMI 2.0 Model Exchange FMUs (the harness integrates them); with ``isolation`` (an
    :class:`eecosim.engine.system.Isolation`) that slave runs in a host process of its own, behind
    :class:`IsolatedSlave`. ``cache``: the set-up cache of :mod:`eecosim.engine.loader.cache` (the description
    parsed once, a co-simulation archive unpacked once; in process only)."""
    md = fmu_cache.description(path) if cache else read_description(path)
    if isolation is not None:   # (the host of an isolated slave reads its own: isolated._in_process_slave)
        return IsolatedSlave(path, name, model_description=md, step_timeout=isolation.step_timeout,
                             memory_limit_mb=isolation.memory_limit_mb, cpu_time_limit_s=isolation.cpu_time_limit_s)
    if md.coSimulation is None and md.modelExchange is not None:
        from eecosim.engine.slaves.me import MeSlave   # imported for a Model Exchange FMU (fmpy and NumPy)

        return MeSlave(path, name, model_description=md)
    # with the cache: an instance an earlier run of this file under this name left reset (FmuSlave.unpark)
    return (cache and FmuSlave.unpark(path, name, md)) or FmuSlave(path, name, model_description=md, cache=cache)
