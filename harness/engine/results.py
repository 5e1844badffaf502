"""Writing a finished run to a folder: time series (CSV), metrics (JSON), metadata (JSON); the folder's lock.

:func:`results_lock` makes one process at a time the writer of a results folder: an exclusive ``flock`` on
``<folder>/.lock`` (the file sweeps lock too, so a run and a sweep exclude each other as well), released by the
system when the holder ends, even by SIGKILL. A second process is refused at once with an
:class:`eecosim.engine.errors.OutputError` naming the folder and the holder's pid; it has written nothing there.
The lock is re-entrant within a process (``eecosim run`` holds it around :func:`eecosim.engine.run.run_system`,
which takes it again).

:func:`read_meta` is how every reader of a run folder gets its ``meta.json``: a run writes ``status: "running"``
with its ``pid`` and ``host`` at the start and its outcome at the end, so a ``"running"`` folder whose lock nobody
holds any more (its process was killed, or crashed in an FMU's native code, before it could write anything) is a
crashed run. The reader says so (``status: "crashed"``, outcome ``crash``, the rows the time series kept) and, when
it can take the lock, writes that into ``meta.json``, so the file does not say "running" for ever.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

from eecosim.engine.errors import OutputError


def __getattr__(name: str):
    if name == "importlib_metadata":      # imported where the versions are read (see package_versions)
        from importlib import metadata

        return metadata
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

LOCK_FILE = ".lock"

_HELD: dict[str, list] = {}        # real path of a folder -> [lock file, depth], the folders this process holds

_HELD_GUARD = threading.Lock()


def _holder(lock: Path) -> str:
    try:
        text = lock.read_text().split()
    except OSError:
        return ""
    return f" (pid {text[0]})" if text and text[0].isdigit() else ""


@contextmanager
def results_lock(out_dir: str | Path, what: str = "results"):
    """Hold the exclusive lock of the results folder ``out_dir`` (created if missing) for the ``with`` block; an
    OutputError naming the folder if another process holds it (nothing is waited for, nothing written)."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{what} folder {out} is not writable (cannot create it): {exc.strerror or exc}") from None
    key = os.path.realpath(out)
    with _HELD_GUARD:
        held = _HELD.get(key)
        if held is not None:
            held[1] += 1
    if held is not None:
        try:
            yield out
        finally:
            with _HELD_GUARD:
                held[1] -= 1
        return
    lock = out / LOCK_FILE
    try:
        f = open(lock, "a+")
    except OSError as exc:
        raise OutputError(f"{what} folder {out} is not writable (cannot create its lock file {lock.name}): "
                          f"{exc.strerror or exc}") from None
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        fcntl = None
    if fcntl is not None:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            raise OutputError(f"another process{_holder(lock)} is writing to the {what} folder {out} (it holds "
                              f"{lock}); refused, nothing written: wait for it to finish or choose another "
                              f"folder") from None
    try:
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
    except OSError:
        pass
    with _HELD_GUARD:
        _HELD[key] = [f, 1]
    try:
        yield out
    finally:
        with _HELD_GUARD:
            _HELD.pop(key, None)
        f.close()                  # closing the file releases the lock

def lock_is_held(out_dir: str | Path) -> bool:
    """Whether a process holds the lock of the results folder ``out_dir`` (this one, or another)."""
    out = Path(out_dir)
    if os.path.realpath(out) in _HELD:
        return True
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, nobody can be told to hold it
        return False
    try:
        f = open(out / LOCK_FILE, "a+")
    except OSError:
        return False
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        f.close()   # releases it again at once
    return False


def _last_row(path: Path) -> tuple[int, float | None]:
    """(rows, time of the last whole row) of a time-series CSV file written by the Recorder (0, None: none)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return 0, None
    lines = data.split(b"\n")
    if lines and lines[-1] != b"":   # a torn last line
        lines = lines[:-1]
    lines = [ln for ln in lines if ln]
    if len(lines) < 2:
        return 0, None
    try:
        return len(lines) - 1, float(lines[-1].split(b",", 1)[0])
    except ValueError:
        return len(lines) - 1, None


def read_meta(out_dir: str | Path, repair: bool = True) -> dict:
    """``meta.json`` of the run folder ``out_dir``, with a ``"running"`` run whose process is gone (nobody holds the
    folder's lock) reported as ``"crashed"``: ``error`` says which process, ``rows`` and ``last_time`` what the time
    series kept. With ``repair`` the corrected record is written back when the lock can be taken (a read-only
    folder is only read). OutputError naming the file when there is no readable ``meta.json``."""
    out = Path(out_dir)
    path = out / "meta.json"
    try:
        meta = json.loads(path.read_text())
    except OSError as exc:
        raise OutputError(f"{out} is not a run folder: cannot read {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise OutputError(f"{path} is not valid JSON: {exc}") from None
    if meta.get("status") != "running" or lock_is_held(out):
        return meta
    rows, last = _last_row(out / "timeseries.csv")
    who = f"pid {meta['pid']}" if meta.get("pid") else "its process"
    if meta.get("host"):
        who += f" on {meta['host']}"
    at = f"; timeseries.csv kept {rows} rows, up to t = {last:.9g} s" if last is not None else \
        "; timeseries.csv kept no rows"
    meta.update({"status": "crashed", "rows": rows, "last_time": last,
                 "error": {"type": "ProcessDied", "category": "crash",
                           "message": f"the process that wrote this run ({who}) ended without recording an outcome: "
                                      f"it was killed or crashed (e.g. in an FMU's native code){at}"}})
    if repair:
        try:
            with results_lock(out, "run"):
                again = json.loads(path.read_text())
                if again.get("status") == "running" and again.get("pid") == meta.get("pid"):
                    write_json(path, meta)
        except (OutputError, OSError, ValueError):
            pass
    return meta


PACKAGES = ("eecosim", "numpy", "scipy", "pandas", "matplotlib", "fmpy", "pythonfmu")


_VERSIONS: tuple | None = None   # (found, fingerprint, versions) of the last package_versions() of this process
_ONCE = threading.local()         # .versions: package_versions()'s answer within a versions_once() block


@contextmanager
def versions_once():
    """Within the block :func:`package_versions` is read once in this thread and its answer reused: the runs of
    one study point (a design evaluation's 29 runs) record the versions they started with, without checking the
    installed packages' folders again for every run. Nested blocks share the outer one's answer."""
    if getattr(_ONCE, "versions", None) is not None:
        yield
        return
    _ONCE.versions = {}
    try:
        yield
    finally:
        _ONCE.versions = None


def _stat(path: str) -> tuple:
    try:
        st = os.stat(path)
    except OSError:
        return (path, None)
    return (path, st.st_mtime_ns, st.st_size)


def _installs_into(p: str, found: list[str]) -> bool:
    """Whether the ``sys.path`` folder ``p`` is one packages are installed into: a site-packages or dist-packages
    folder, or one a distribution of ``found`` is in. Other folders on ``sys.path`` (the working directory, a
    script's folder, a source tree) change all the time and are not watched."""
    base = os.path.basename(os.path.normpath(p))
    return base in ("site-packages", "dist-packages") or any(os.path.dirname(f) == p for f in found)


def _fingerprint(found: list[str]) -> list:
    """What the versions were read from: the interpreter, ``sys.path`` and the stat of the folders of it packages
    are installed into (:func:`_installs_into`) and of the distributions' metadata folders ``found``, the kernel
    (``platform.platform()`` names it)."""
    return [sys.executable, list(_stat(sys.executable)), list(sys.path), list(os.uname()),
            [list(_stat(p)) for p in [*(q for q in sys.path if q and _installs_into(q, found)), *found]]]


def _saved_path() -> Path | None:
    from eecosim.engine.cachedir import cache_dir

    folder = cache_dir("versions")
    if folder is None:
        return None
    import hashlib

    key = hashlib.sha256(json.dumps([sys.executable, sys.path]).encode()).hexdigest()[:16]
    return folder / f"{key}.json"


def _saved_versions() -> tuple | None:
    """(found, fingerprint, versions) another process of this interpreter and ``sys.path`` saved, or None."""
    path = _saved_path()
    try:
        saved = json.loads(path.read_text()) if path is not None else None
        return saved["found"], saved["fingerprint"], saved["versions"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages a run depends on (None where not installed). Read once and reused while
    nothing they were read from changed (:func:`_fingerprint`: the folders of ``sys.path`` -- an install or
    removal changes their modification time --, each distribution's metadata folder -- an upgrade in place --, the
    interpreter, the kernel): within a process, and across processes through a small file in the cache folder
    ``versions`` (:mod:`eecosim.engine.cachedir`; written atomically; a damaged or stale one is read again)."""
    memo = getattr(_ONCE, "versions", None)
    if memo:
        return dict(memo)
    out = _package_versions()
    if memo is not None:
        memo.update(out)
    return out


def _package_versions() -> dict[str, str | None]:
    global _VERSIONS
    if _VERSIONS is None:
        _VERSIONS = _saved_versions()
    if _VERSIONS is not None:
        found, fp, out = _VERSIONS
        if isinstance(found, list) and fp == _fingerprint(found):
            return dict(out)
    from importlib import metadata as importlib_metadata   # only when the versions are read again (~20 ms)

    out, found = {}, []
    for name in PACKAGES:
        try:
            dist = importlib_metadata.distribution(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = None
            continue
        out[name] = dist.version
        where = getattr(dist, "_path", None)
        if where is not None:
            found.append(str(where))
    out["python"] = sys.version.split()[0]
    out["platform"] = platform.platform()
    fp = _fingerprint(found)
    _VERSIONS = (found, fp, dict(out))
    path = _saved_path()
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"found": found, "fingerprint": fp, "versions": out}))
            tmp.replace(path)
        except OSError:
            pass   # an unwritable cache: the versions are read again by the next process
    return out


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def write_json(path: str | Path, obj) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n")
    tmp.replace(path)
    return path


def write_csv(path: str | Path, df, float_format: str = "%.10g") -> Path:
    """``df.to_csv(path, index=False, float_format=float_format)``, the same bytes, several times faster for the
    frames of float, integer and boolean columns the solvers return: one ``%`` per row formats all its values (a
    reference solve's 74,000 rows x 25 columns in 0.4 s rather than 3 s). Other frames (text, dates, names that need
    quoting) and rows holding a NaN (written empty, as pandas does) take pandas' own way."""
    import numpy as np

    path = Path(path)
    cols = list(df.columns)
    kinds = [df[c].dtype.kind for c in cols] if len(set(cols)) == len(cols) else None
    if (kinds is None or not cols or any(k not in "fiub" for k in kinds)
            or any(not isinstance(c, str) or any(ch in c for ch in ',"\r\n') or c.strip() != c for c in cols)):
        df.to_csv(path, index=False, float_format=float_format)
        return path
    spec = {"f": float_format, "i": "%d", "u": "%d", "b": "%s"}
    nl = os.linesep   # pandas' line terminator
    fmt = ",".join(spec[k] for k in kinds) + nl
    columns = [df[c].to_numpy() for c in cols]
    floats = [a for a, k in zip(columns, kinds) if k == "f"]
    nan_rows = np.zeros(len(df), dtype=bool)
    for a in floats:
        nan_rows |= np.isnan(a)
    lists = [a.tolist() for a in columns]
    with open(path, "w", newline="") as f:
        f.write(",".join(cols) + nl)
        if not nan_rows.any():
            f.writelines(fmt % row for row in zip(*lists))
        else:
            cell = [(lambda v, s=spec[k]: "" if v != v else s % v) if k == "f" else
                    (lambda v, s=spec[k]: s % v) for k in kinds]
            for row, bad in zip(zip(*lists), nan_rows.tolist()):
                f.write(",".join(c(v) for c, v in zip(cell, row)) + nl if bad else fmt % row)
    return path


def write_run(out_dir: str | Path, df, metrics: dict, meta: dict) -> dict[str, Path]:
    """Write ``timeseries.csv``, ``metrics.json`` and ``meta.json`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"timeseries": out / "timeseries.csv", "metrics": out / "metrics.json", "meta": out / "meta.json"}
    write_csv(paths["timeseries"], df)
    write_json(paths["metrics"], metrics)
    write_json(paths["meta"], {**meta, "versions": package_versions()})
    return paths
