"""FMU and SSP archives: checked from their central directory, extracted entry by entry (see the package docstring)."""

from __future__ import annotations

import io
import lzma
import os
import shutil
import stat
import struct
import tempfile
import zipfile
import zlib
from pathlib import Path, PurePosixPath, PureWindowsPath

from eecosim.engine.errors import FmuLoadError, FmuValidationError

MAX_UNPACKED_BYTES = 1 << 30      # an archive may unpack to at most 1 GiB

MAX_ENTRIES = 10_000              # and hold at most this many entries

MAX_RATIO = 200                   # an entry larger than RATIO_MIN_BYTES may be compressed at most 200 : 1

RATIO_MIN_BYTES = 1 << 20

MODEL_DESCRIPTION = "modelDescription.xml"

TEMP_PREFIX = "eecosim-fmu-"

_COPY_CHUNK = 1 << 20


def _sizes(n: int) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n} bytes ({n / size:.1f} {unit})"
    return f"{n} bytes"


def _not_a_zip(path: Path, what: str, exc: Exception) -> str:
    """Why ``path`` cannot be opened as a zip: not one at all, or truncated (naming the entry cut off)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        return f"{path} cannot be read: {e}"
    if not data.startswith(b"PK\x03\x04"):
        head = data[:8]
        return (f"{path} is not a ZIP archive (not a valid {what} archive: {len(data)} bytes starting with "
                f"{head!r}): {exc}")
    # a zip whose end (central directory) is missing: walk the local headers to name the entry cut off
    pos, last = 0, None
    while pos + 30 <= len(data) and data[pos:pos + 4] == b"PK\x03\x04":
        flags, csize = struct.unpack_from("<H", data, pos + 6)[0], struct.unpack_from("<I", data, pos + 18)[0]
        nlen, xlen = struct.unpack_from("<HH", data, pos + 26)
        name = data[pos + 30:pos + 30 + nlen].decode("utf-8" if flags & 0x800 else "cp437", "replace")
        start = pos + 30 + nlen + xlen
        if flags & 0x08:          # sizes in a data descriptor after the data: cannot walk further
            last = None
            break
        if start + csize > len(data):
            return (f"{path} is a truncated ZIP archive ({len(data)} bytes): entry {name!r} is cut off after "
                    f"{max(0, len(data) - start)} of its {csize} compressed bytes, and the central directory "
                    f"is missing: {exc}")
        last, pos = name, start + csize
    after = f" after entry {last!r}" if last else ""
    return f"{path} is a truncated or corrupt ZIP archive (no central directory{after}; {len(data)} bytes): {exc}"


def check_zip(path: str | Path, *, what: str = "FMU", error: type[Exception] = FmuLoadError,
              max_bytes: int | None = None, max_entries: int | None = None,
              max_ratio: float | None = None) -> list[zipfile.ZipInfo]:
    """The entries of the zip archive at ``path`` after every safety check of the module docstring.

    ``what`` names the kind of archive in messages; ``error`` is the exception type raised (FmuLoadError for
    FMUs, SystemFileError for SSP archives); the limits default to the module's.
    """
    path = Path(path)
    max_bytes = MAX_UNPACKED_BYTES if max_bytes is None else max_bytes
    max_entries = MAX_ENTRIES if max_entries is None else max_entries
    max_ratio = MAX_RATIO if max_ratio is None else max_ratio
    if not path.exists():
        raise error(f"{what} file {path} does not exist")
    if not path.is_file():
        raise error(f"{what} file {path} is not a regular file")
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise error(_not_a_zip(path, what, exc)) from None
    except (OSError, ValueError, EOFError, NotImplementedError, struct.error, zipfile.LargeZipFile) as exc:
        # NotImplementedError: a central directory asking for a zip version zipfile does not read (a flipped byte)
        raise error(f"{path} is not a readable ZIP archive (not a valid {what} archive): "
                    f"{type(exc).__name__}: {exc}") from None
    with zf:
        infos = zf.infolist()
    if len(infos) > max_entries:
        raise error(f"{path}: {len(infos)} entries, more than the {max_entries} allowed; refused before extraction")
    seen: dict[str, str] = {}
    files: dict[str, str] = {}      # key -> name of every file entry
    folders: dict[str, str] = {}    # key of every folder some entry lies in -> the first such entry
    total = compressed = 0
    for info in infos:
        name = info.filename
        where = f"{path}: entry {name!r}"
        if not name or not name.strip("/"):
            raise error(f"{where} has an empty name; refused")
        if (name.startswith(("/", "\\")) or PurePosixPath(name).is_absolute()
                or PureWindowsPath(name).is_absolute() or PureWindowsPath(name).drive or ":" in name):
            raise error(f"{where} has an absolute path or a drive letter; refused, not sanitised")
        if "\\" in name:
            raise error(f"{where} contains a backslash (zip paths use '/'); refused, not sanitised")
        if "\x00" in name or any(ord(c) < 32 for c in name):
            raise error(f"{where} contains control characters; refused")
        parts = name.split("/")
        if ".." in parts:
            raise error(f"{where} has a '..' component (leaves the archive folder); refused, not sanitised")
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise error(f"{where} is a symbolic link; refused (never followed)")
        if stat.S_IFMT(mode) and not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            raise error(f"{where} is a special file (mode {oct(mode)}); refused")
        if info.flag_bits & 0x1:
            raise error(f"{where} is encrypted; refused")
        key = "/".join(p for p in parts if p not in ("", ".")).casefold()
        if key in seen:
            other = seen[key]
            also = "" if other == name else f" (same as entry {other!r})"
            raise error(f"{where} is a duplicate entry name{also}; refused (ambiguous content)")
        seen[key] = name
        if not info.is_dir():
            files[key] = name
        segs = key.split("/")
        for i in range(1, len(segs)):
            folders.setdefault("/".join(segs[:i]), name)
        total += info.file_size
        compressed += info.compress_size
        if info.file_size > RATIO_MIN_BYTES and info.file_size > max_ratio * max(info.compress_size, 1):
            raise error(f"{where} expands {info.file_size / max(info.compress_size, 1):.0f}:1 "
                        f"({_sizes(info.compress_size)} -> {_sizes(info.file_size)}), more than the "
                        f"{max_ratio:g}:1 allowed (zip bomb?); refused before extraction")
    for key, name in files.items():
        if key in folders:
            raise error(f"{path}: entry {name!r} is a file, but entry {folders[key]!r} lies inside it as in a "
                        f"folder; refused (the archive cannot be extracted)")
    if total > max_bytes:
        raise error(f"{path}: {len(infos)} entries unpack to {_sizes(total)} (from {_sizes(compressed)} "
                    f"compressed), more than the {_sizes(max_bytes)} allowed (zip bomb?); refused before "
                    f"extraction")
    return infos


def check_archive(path: str | Path, **limits) -> list[zipfile.ZipInfo]:
    """The FMU archive's entries after every safety check (:func:`check_zip`); FmuLoadError naming the file and
    the entry otherwise, FmuValidationError if it has no modelDescription.xml at its root."""
    infos = check_zip(path, what="FMU", error=FmuLoadError, **limits)
    names = {i.filename for i in infos}
    if MODEL_DESCRIPTION not in names:
        nested = sorted(n for n in names if n.endswith("/" + MODEL_DESCRIPTION))
        hint = (f" (it has {nested[0]!r}: was the FMU's folder zipped instead of its content?)" if nested else "")
        raise FmuValidationError(f"{path} does not contain {MODEL_DESCRIPTION}{hint}")
    return infos


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path, error) -> bytes:
    out = io.BytesIO()
    _copy_member(zf, info, out, path, error)
    return out.getvalue()


def _copy_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, dst, path, error) -> int:
    """Copy one checked entry into the file object ``dst``; never more bytes than it declares."""
    written = 0
    try:
        with zf.open(info) as src:
            while True:
                chunk = src.read(_COPY_CHUNK)
                if not chunk:
                    break
                written += len(chunk)
                if written > info.file_size:
                    raise error(f"{path}: entry {info.filename!r} holds more data than the {info.file_size} "
                                f"bytes it declares; refused")
                dst.write(chunk)
    except (zipfile.BadZipFile, zlib.error, lzma.LZMAError, EOFError, RuntimeError, NotImplementedError, ValueError,
            OSError, struct.error) as exc:
        raise error(f"{path}: entry {info.filename!r} is corrupt or truncated (cannot be extracted): "
                    f"{type(exc).__name__}: {exc}") from None
    if written != info.file_size:
        raise error(f"{path}: entry {info.filename!r} is truncated: {written} of {info.file_size} bytes")
    return written


def safe_extract(path: str | Path, infos: list[zipfile.ZipInfo], dest: str | Path, *,
                 error: type[Exception] = FmuLoadError) -> Path:
    """Extract the entries ``infos`` (from :func:`check_zip`) of the archive at ``path`` into the existing folder
    ``dest``, one by one; ``error`` naming the entry if one cannot be written or would leave ``dest``."""
    path, dest = Path(path), Path(dest)
    base = dest.resolve()
    with zipfile.ZipFile(path) as zf:
        for info in infos:
            parts = [p for p in info.filename.split("/") if p not in ("", ".")]
            if not parts:
                continue
            target = base.joinpath(*parts)
            if os.path.commonpath([str(base), str(target.resolve())]) != str(base):   # defence in depth
                raise error(f"{path}: entry {info.filename!r} leaves the extraction folder; refused")
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True, mode=0o700)
                continue
            target.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            if os.path.commonpath([str(base), str(target.parent.resolve())]) != str(base):
                raise error(f"{path}: entry {info.filename!r} leaves the extraction folder; refused")
            try:
                dst = open(target, "xb")
            except OSError as exc:
                raise error(f"{path}: entry {info.filename!r} cannot be written to {target}: {exc}") from None
            with dst:
                _copy_member(zf, info, dst, path, error)
    return dest


def extract_fmu(path: str | Path, target: str | None = None) -> str:
    """Check, then extract the FMU into a new private folder ``eecosim-fmu-*`` (under ``target`` if given, else
    the system temporary folder); returns that folder. It is removed again if extraction fails."""
    infos = check_archive(path)
    d = os.path.abspath(tempfile.mkdtemp(prefix=TEMP_PREFIX, dir=target))  # fmpy makes a file URI of it
    try:
        safe_extract(path, infos, d, error=FmuLoadError)
    except BaseException:
        shutil.rmtree(d, ignore_errors=True)
        raise
    return d


def verify_crc(path: str | Path, infos: list[zipfile.ZipInfo] | None = None) -> None:
    """Read every entry once (CRC and length checked); FmuLoadError naming the first corrupt entry."""
    infos = check_archive(path) if infos is None else infos
    with zipfile.ZipFile(path) as zf:
        for info in infos:
            if not info.is_dir():
                _copy_member(zf, info, _Null(), path, FmuLoadError)


class _Null:
    def write(self, data):
        return len(data)
