"""The folder of eecosim's caches shared by processes: ``$EECOSIM_CACHE_DIR``, else ``$XDG_CACHE_HOME/eecosim``,
else ``~/.cache/eecosim``; ``EECOSIM_CACHE_DIR=off`` (also 0, no, false or empty) turns every cache off. Each cache
has a subfolder: ``fmus`` (unpacked FMU archives, :mod:`eecosim.engine.loader.cache`), ``descriptions`` (checked
model descriptions, the same module), ``versions`` (the installed package versions,
:func:`eecosim.engine.results.package_versions`), ``objects`` (the native FMUs' compiled objects,
:func:`eecosim.fmus.native.build.compile_object`)."""

from __future__ import annotations

import os
from pathlib import Path

OFF = ("off", "0", "no", "false", "")


def cache_dir(sub: str) -> Path | None:
    """The cache folder ``sub`` (not created here), None when the caches are off."""
    env = os.environ.get("EECOSIM_CACHE_DIR")
    if env is not None:
        if env.strip().lower() in OFF:
            return None
        return Path(env) / sub
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "eecosim" / sub
