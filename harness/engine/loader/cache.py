"""Set-up done once per process: FMU archives unpacked once into a content-addressed cache, model
descriptions parsed once per file version.

**Unpacked FMUs.** :func:`unpacked` returns the folder ``<root>/<sha256 of the archive>`` holding the archive's
checked entries (:func:`eecosim.engine.loader.archive.check_archive`, :func:`~.archive.safe_extract`: every
check of a private extraction). The folder is keyed by the archive's content, so a rebuilt FMU gets a new one and
a folder never changes once it exists. Processes share it safely: one extracts at a time (``flock`` on
``<root>/.<sha256>.lock``), into a staging folder renamed into place atomically (a reader never sees a half
written folder; a process that finds the folder there uses it without extracting). ``<root>`` is
``$EECOSIM_CACHE_DIR/fmus``, else ``$XDG_CACHE_HOME/eecosim/fmus``, else ``~/.cache/eecosim/fmus``, created mode
0700; ``EECOSIM_CACHE_DIR=off`` (or a root that cannot be created) turns the cache off: every load extracts
privately as before.

A cached folder is lent to one live instance at a time (:func:`release` gives it back): the dynamic loader opens
a library once per path, so a second instance alive at the same time (two components of one FMU, a pythonfmu FMU's
interpreter state) gets a private extraction of its own, as without the cache.

**Model descriptions.** :func:`description` is :func:`eecosim.engine.loader.read_description` memoized by the
file's resolved path, size and modification time (a changed file is read again; failures are not memoized), and
kept across processes: a description that passed every check is written to ``<cache>/descriptions/<key>.json``
(:mod:`eecosim.engine.loader.records`), the key the SHA-256 of the ``modelDescription.xml`` bytes, of the names
of the FMU's entries (what the bundle and PythonFMU fields are read from) and of the code that checked it (the
contents of this package's reader and of fmpy's reader and checks). The
next process reads that file instead of parsing and validating the XML again (lxml, the XSD schemas, fmpy and
with it NumPy not imported); the archive checks of :func:`eecosim.engine.loader.archive.check_archive` run every
time. The description is the same in both cases: the rebuilt objects of :func:`~.records.from_plain` (also in
the process that checked it, and with the cache off), the values bit for bit those fmpy read.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import threading
from pathlib import Path

from eecosim.engine.cachedir import cache_dir
from eecosim.engine.loader import archive
from eecosim.engine.loader import description as _description
from eecosim.engine.loader import records
from eecosim.engine.loader.description import read_description

_LOCK = threading.Lock()
_LENT: set[str] = set()                      # cached folders lent to a live instance of this process
_DESCRIPTIONS: dict[tuple[str, int, int], object] = {}


def root() -> Path | None:
    """The cache's folder (see the module docstring), None when the cache is off."""
    return cache_dir("fmus")


def _extract_into_cache(path: Path, sha: str, top: Path) -> Path:
    dest = top / sha
    if dest.is_dir():
        return dest
    import fcntl

    with open(top / f".{sha}.lock", "a+") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        if dest.is_dir():            # another process extracted it while this one waited
            return dest
        infos = archive.check_archive(path)
        staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=top))
        try:
            archive.safe_extract(path, infos, staging)
            os.rename(staging, dest)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return dest


def unpacked(path: str | Path, sha256: str | None) -> tuple[str, bool]:
    """(folder holding the FMU at ``path``, whether it is the shared cache's) -- the cache's folder when it is on
    and not lent to another live instance, else a private extraction (removed by the caller)."""
    top = root()
    if top is not None and sha256:
        try:
            top.mkdir(parents=True, exist_ok=True, mode=0o700)
            d = str(_extract_into_cache(Path(path), sha256, top))
        except OSError:
            d = None      # a cache that cannot be written: extract privately
        if d is not None:
            with _LOCK:
                if d not in _LENT:
                    _LENT.add(d)
                    return d, True
    return archive.extract_fmu(path), False


def release(folder: str) -> None:
    """Give the cached ``folder`` back (its instance was freed)."""
    with _LOCK:
        _LENT.discard(folder)


def description(path: str | Path):
    """The checked model description of ``path``: parsed once per file version (path, size, mtime) in this
    process, once per content across processes (see the module docstring)."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        return read_description(path)
    if not p.is_file():
        return read_description(path)
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    md = _DESCRIPTIONS.get(key)
    if md is None:
        md = _DESCRIPTIONS[key] = _checked_description(p)
    return md


_STAMP: str | None = None


def _stamp() -> str:
    """The versions of the code a cached description depends on: the SHA-256 of our reader's files and of fmpy's
    reader and checks (found without importing fmpy)."""
    global _STAMP
    if _STAMP is None:
        files = [Path(_description.__file__), Path(records.__file__)]
        import importlib.util

        try:
            spec = importlib.util.find_spec("fmpy")
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.origin:
            top = Path(spec.origin).parent
            files += [top / "__init__.py", top / "model_description.py", top / "validation.py"]
        parts = [f"format {records.FORMAT}"]
        for f in files:
            try:
                parts.append(f"{f.name}:{hashlib.sha256(f.read_bytes()).hexdigest()}")
            except OSError:
                parts.append(f"{f.name}:-")
        _STAMP = ";".join(parts)
    return _STAMP


def _checked_description(path: Path):
    """read_description's result for the file ``path``, from the descriptions cache where it holds it."""
    xml, infos = _description._xml_bytes(path)     # the archive's checks, every time
    names = [i.filename for i in infos] if infos is not None else _description._folder_names(path)
    h = hashlib.sha256(_stamp().encode())
    h.update(b"\0xml\0" + xml)
    h.update(b"\0names\0" + "\0".join(names).encode("utf-8", "surrogateescape"))
    top = cache_dir("descriptions")
    file = top / f"{h.hexdigest()}.json" if top is not None else None
    if file is not None:
        try:
            md = records.from_plain(json.loads(file.read_text()))
            md.source = str(path)
            return md
        except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError):
            pass                   # not there (or unreadable): checked again and written
    md = _description._describe(path, xml, infos)
    try:
        text = json.dumps(records.to_plain(md), separators=(",", ":"))
    except records.NotPlain:
        return md                  # not representable: used as fmpy read it
    if file is not None:
        tmp = None
        try:                       # written whole and renamed into place: a reader sees no half-written file
            top.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd, tmp = tempfile.mkstemp(prefix=".staging-", suffix=".json", dir=top)
            with os.fdopen(fd, "w") as f:
                f.write(text)
            os.replace(tmp, file)
        except OSError:            # a cache that cannot be written: the next process checks it again
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
    out = records.from_plain(json.loads(text))
    out.source = str(path)
    return out
