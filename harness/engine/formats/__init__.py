"""System file formats: TOML system files (:mod:`.toml`) and SSP 1.0 archives / SSD files (:mod:`.ssp`)."""

from __future__ import annotations

from pathlib import Path

from eecosim.engine.errors import SystemFileError
from eecosim.engine.formats.toml import load_toml
from eecosim.engine.system import System


def load_system(path: str | Path) -> System:
    """Read a system from a .toml file or an SSP archive (.ssp) / system structure description (.ssd)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".ssp", ".ssd"):
        from eecosim.engine.formats.ssp import load_ssp   # imported when needed: it loads FMU archives (fmpy)

        return load_ssp(path)
    if suffix == ".toml":
        return load_toml(path)
    raise SystemFileError(f"{path}: unknown system file type {suffix!r} (expected .toml, .ssp or .ssd)")
