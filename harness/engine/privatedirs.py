"""Folders private to this process: made on first use (``tempfile.mkdtemp``: mode 0700), removed at exit.

The SSP reader's extraction folder and the compiled loop's build folder (when the caches are off) are such folders.
``eecosim`` leaves with ``os._exit`` after FMUs ran (:func:`eecosim.cli.entry`), which skips the interpreter's exit
handlers; it calls :func:`remove_all` first, so no run leaves them behind in the temporary folder."""

from __future__ import annotations

import atexit
import shutil
import tempfile
import threading

_LOCK = threading.Lock()
_MADE: list[str] = []


def private_dir(prefix: str) -> str:
    """A new folder ``<prefix>XXXXXXXX`` in the temporary folder, removed when this process ends."""
    with _LOCK:
        d = tempfile.mkdtemp(prefix=prefix)
        if not _MADE:
            atexit.register(remove_all)
        _MADE.append(d)
        return d


def remove_all() -> None:
    """Remove every folder :func:`private_dir` made (what is in them too)."""
    with _LOCK:
        while _MADE:
            shutil.rmtree(_MADE.pop(), ignore_errors=True)
