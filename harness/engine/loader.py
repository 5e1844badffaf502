"""Loading FMUs safely: every load-time check in one place (catalog items 1-18 of ../shared/FAULTS.md §8).

Archives (:func:`check_zip`, used for FMUs and, by :mod:`harness.engine.formats.ssp`, for SSP archives) are checked from their
central directory before anything is extracted and refused, not sanitised, when

* the file is not a ZIP archive (or is truncated: the entry cut off is named),
* an entry has an empty name, an absolute path, a drive letter, a backslash or a ``..`` component,
* an entry is a symbolic link or another special file, or is encrypted,
* two entries have the same name (compared after dropping ``.`` components and case folding),
* the archive has more than :data:`MAX_ENTRIES` entries, unpacks to more than :data:`MAX_UNPACKED_BYTES`, or an
  entry larger than :data:`RATIO_MIN_BYTES` is compressed more than :data:`MAX_RATIO` : 1 (zip bombs).

:func:`safe_extract` writes the checked entries one by one (never ``extractall``), checks that each resolved
target stays inside the folder, never writes more bytes than an entry declares and names the entry whose data is
corrupt (bad CRC, truncated). :func:`extract_fmu` extracts into a new private folder (``eecosim-fmu-*``, mode 0700)
and removes it again when extraction fails; :class:`harness.engine.slaves.FmuSlave` removes it in ``free()``.

``modelDescription.xml`` (:func:`read_description`) is parsed by a hardened lxml parser (no entity expansion, no
DTD, no network) and refused if it has a DOCTYPE; ``fmiVersion`` must be 2.0 or 3.x; the XML is then validated
against fmpy's XSD schema, checked for duplicate variable names and value references and by fmpy's semantic
checks, and every problem is reported at once with its line (and column) and variable name (fmpy's semantic
checks only warn, ``warnings``: PythonFMU 0.7 writes FMUs that fail some). Only then is it handed to fmpy, as
exactly the bytes that were checked.

:func:`check_binary` (after extraction) and :func:`preflight_fmu` (from the zip listing alone, without extracting
or loading anything) require ``binaries/<platform>/<modelIdentifier><ext>``; :func:`load_error` turns a failed
``dlopen`` into an FmuLoadError with a hint (wrong architecture, not a shared library, a missing dependency,
PythonFMU's libpython) and puts the process back into its working directory (fmpy leaves it in the FMU's removed
folder when dlopen fails).

PythonFMU FMUs run in the host's interpreter and import their modules by name into its shared ``sys.modules``.
The loader records the modules each one carries in ``resources/`` (the entry module included) with a digest of
their files, and refuses to load an FMU whose module of some name differs from the one another FMU brought into
this process, or from the host's own module of that name: the FMU would silently run that other code. Before the
first PythonFMU FMU loads it imports the host's ``pythonfmu`` (else the copy embedded in the FMU is imported from
its temporary folder) and it drops removed extraction folders from ``sys.path``. Our own FMUs (fmus/build.py)
bundle their code as ``eecosim_<Name>_<source hash>``, whose hash :func:`read_description` and
:func:`preflight_fmu` report (``bundle_hash``) for run metadata.
"""

from __future__ import annotations

import ast
import collections
import copy
import hashlib
import json
import io
import os
import platform as _host
import re
import shutil
import stat
import struct
import sys
import sysconfig
import tempfile
import threading
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

from harness.engine.errors import FmuLoadError, FmuValidationError, UnsupportedFmu

MAX_UNPACKED_BYTES = 1 << 30      # an archive may unpack to at most 1 GiB
MAX_ENTRIES = 10_000              # and hold at most this many entries
MAX_RATIO = 200                   # an entry larger than RATIO_MIN_BYTES may be compressed at most 200 : 1
RATIO_MIN_BYTES = 1 << 20
MODEL_DESCRIPTION = "modelDescription.xml"
TEMP_PREFIX = "eecosim-fmu-"

_COPY_CHUNK = 1 << 20


# ------------------------------------------------------------------------------------------------ archives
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
    except (OSError, ValueError, EOFError) as exc:
        raise error(f"{path} is not a ZIP archive (not a valid {what} archive): {exc}") from None
    with zf:
        infos = zf.infolist()
    if len(infos) > max_entries:
        raise error(f"{path}: {len(infos)} entries, more than the {max_entries} allowed; refused before extraction")
    seen: dict[str, str] = {}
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
        total += info.file_size
        compressed += info.compress_size
        if info.file_size > RATIO_MIN_BYTES and info.file_size > max_ratio * max(info.compress_size, 1):
            raise error(f"{where} expands {info.file_size / max(info.compress_size, 1):.0f}:1 "
                        f"({_sizes(info.compress_size)} -> {_sizes(info.file_size)}), more than the "
                        f"{max_ratio:g}:1 allowed (zip bomb?); refused before extraction")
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
    except (zipfile.BadZipFile, zlib.error, EOFError, RuntimeError, NotImplementedError, ValueError,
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


# ------------------------------------------------------------------------------------------------ the XML
_DOCTYPE_NEEDLES = tuple((tag, tag.encode(enc)) for tag in ("<!DOCTYPE", "<!ENTITY")
                         for enc in ("utf-8", "utf-16-le", "utf-16-be", "utf-32-le", "utf-32-be"))


def _hardened_parser():
    from lxml import etree

    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
                           huge_tree=False, collect_ids=False)


def parse_xml(data: bytes, where: str):
    """Parse untrusted XML bytes: refused (FmuValidationError) if it has a DOCTYPE or ENTITY declaration
    (XXE, billion laughs), before the parser sees it; parsed with entity expansion, DTD loading and network
    access off; not well-formed XML is reported with line and column. Returns the root element."""
    from lxml import etree

    for tag, needle in _DOCTYPE_NEEDLES:
        i = data.find(needle)
        if i >= 0:
            line = data[:i].count(b"\n") + 1 if needle == tag.encode() else None
            at = f" (line {line})" if line else ""
            raise FmuValidationError(f"{where} has a {tag[2:]} declaration{at}; refused (DTDs and entities are "
                                     f"not allowed: no entity is expanded, nothing is fetched)")
    try:
        root = etree.fromstring(data, _hardened_parser())
    except etree.XMLSyntaxError as exc:
        line, col = (exc.position if getattr(exc, "position", None) else (exc.lineno, 0))
        msg = re.sub(r",? line \d+, column \d+\s*$", "", getattr(exc, "msg", None) or str(exc))
        raise FmuValidationError(f"{where} is not well-formed XML (line {line}, column {col}): {msg}",
                                 [f"line {line}, column {col}: {msg}"]) from None
    except ValueError as exc:
        raise FmuValidationError(f"{where} cannot be parsed: {exc}") from None
    if root is None:
        raise FmuValidationError(f"{where} is empty")
    docinfo = root.getroottree().docinfo
    if docinfo.doctype or docinfo.internalDTD is not None or docinfo.externalDTD is not None:
        raise FmuValidationError(f"{where} has a DOCTYPE declaration; refused")
    return root


_SCHEMAS: dict[str, Any] = {}
_SCHEMA_LOCK = threading.Lock()


def _schema(major: str):
    from lxml import etree
    import fmpy

    with _SCHEMA_LOCK:
        if major not in _SCHEMAS:
            f = Path(fmpy.__file__).parent / "schema" / f"fmi{major}" / f"fmi{major}ModelDescription.xsd"
            _SCHEMAS[major] = etree.XMLSchema(etree.parse(str(f)))
        return _SCHEMAS[major]


def _variable_elements(root, fmi3: bool) -> list:
    mv = root.find("ModelVariables")
    if mv is None:
        return []
    if fmi3:
        return [el for el in mv if isinstance(el.tag, str)]
    return [el for el in mv if el.tag == "ScalarVariable"]


def _variable_at(root, line: int, variables: list) -> str | None:
    """The name of the variable whose element (or a child of it) starts at ``line``."""
    owner = {}
    for v in variables:
        for el in v.iter():
            owner.setdefault(el.sourceline, v.get("name"))
    return owner.get(line)


_BASE2 = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}


def _xml_problems(root, fmi3: bool) -> list[str]:
    """Schema violations and duplicate names and value references, each with line and variable name."""
    problems = []
    variables = _variable_elements(root, fmi3)
    schema = _schema("3" if fmi3 else "2")
    if not schema.validate(root):
        for e in schema.error_log:
            name = _variable_at(root, e.line, variables)
            var = f" (variable {name!r})" if name else ""
            problems.append(f"line {e.line}, column {e.column}{var}: {e.message}")
    names: dict[str, int] = {}
    vrs: dict[tuple, Any] = {}
    for v in variables:
        name, line = v.get("name"), v.sourceline
        if name in names:
            problems.append(f"line {line}: variable {name!r} has the same name as the variable at line "
                            f"{names[name]}")
        else:
            names[name] = line
        vr = v.get("valueReference")
        if vr is None:
            continue                               # the schema reports it
        if fmi3:
            key, kind = (vr,), v.tag
        else:
            typ = next((c for c in v if isinstance(c.tag, str) and c.tag in _BASE2), None)
            kind = _BASE2.get(typ.tag) if typ is not None else None
            key = (kind, vr)
        if key in vrs:
            other = vrs[key]
            if fmi3:
                problems.append(f"line {line}: variable {name!r} has the same valueReference {vr} as variable "
                                f"{other.get('name')!r} (line {other.sourceline}); FMI 3.0 value references "
                                f"are unique")
            elif _illegal_alias(v, other):
                problems.append(f"line {line}: variable {name!r} has the same valueReference {vr} as {kind} "
                                f"variable {other.get('name')!r} (line {other.sourceline}), and they cannot be "
                                f"aliases: {_illegal_alias(v, other)}")
        else:
            vrs[key] = v
    return problems


def _illegal_alias(a, b) -> str:
    """Why two FMI 2.0 variables of one base type sharing a value reference cannot be an alias set ('' if they
    can: FMI 2.0 §2.2.7 allows at most one start value and at most one settable variable per alias set)."""
    def start(v):
        return any(isinstance(c.tag, str) and c.get("start") is not None for c in v)

    def settable(v):
        return v.get("causality") in ("input", "parameter", "structuralParameter")

    if start(a) and start(b):
        return "both have a start value"
    if settable(a) and settable(b):
        return "both can be set (causality input/parameter)"
    return ""


def _fmpy_read(xml: bytes):
    """fmpy's ModelDescription of exactly these (checked) bytes."""
    from fmpy import read_model_description

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr(MODEL_DESCRIPTION, xml)
    buf.seek(0)
    return read_model_description(buf, validate=False)


def _semantic_problems(md) -> list[str]:
    """fmpy's semantic checks (start values, causality x variability x initial, units, ...), as warnings: PythonFMU
    0.7 itself writes FMUs that fail some (Integer outputs with variability "continuous", outputs with
    initial="exact" but no start value). The duplicate-name check is left out (ours reports both lines)."""
    from fmpy.validation import validate_model_description

    try:
        found = validate_model_description(md, validate_variable_names=False, validate_model_structure=False)
    except Exception as exc:  # pragma: no cover - fmpy's checks trip over what the schema already reported
        return [f"fmpy's semantic checks failed: {type(exc).__name__}: {exc}"]
    return [p for p in found if "is not unique" not in p]


def _xml_bytes(path: Path) -> tuple[bytes, list[zipfile.ZipInfo] | None]:
    if path.is_dir():
        f = path / MODEL_DESCRIPTION
        if not f.is_file():
            raise FmuValidationError(f"{path} does not contain {MODEL_DESCRIPTION}")
        return f.read_bytes(), None
    if path.is_file() and path.suffix.lower() == ".xml":
        return path.read_bytes(), None
    infos = check_archive(path)
    with zipfile.ZipFile(path) as zf:
        return _read_member(zf, zf.getinfo(MODEL_DESCRIPTION), path, FmuLoadError), infos


def read_description(path: str | Path):
    """The FMU's model description (fmpy's ModelDescription) after the archive checks and the XML checks of the
    module docstring; FmuLoadError or its subclasses naming the file otherwise.

    ``path``: an .fmu, an extracted FMU folder or a modelDescription.xml. The returned object also has
    ``source`` (``path``), ``bundle`` (the ``eecosim_<Name>_<hash>`` package our build bundles, or None),
    ``bundle_hash`` (its source hash prefix, or None), ``pythonfmu`` (PythonFMU version, or None) and ``warnings``
    (what fmpy's semantic checks found: start values, causality x variability x initial, units).
    """
    path = Path(path)
    xml, infos = _xml_bytes(path)
    return _describe(path, xml, infos)


def _describe(path: Path, xml: bytes, infos):
    where = f"{path} ({MODEL_DESCRIPTION})" if path.suffix.lower() != ".xml" else str(path)
    root = parse_xml(xml, where)
    if root.tag != "fmiModelDescription":
        raise FmuValidationError(f"{where}: the root element is <{root.tag}>, not <fmiModelDescription>")
    version = root.get("fmiVersion")
    if version != "2.0" and not (version or "").startswith("3."):
        missing = " (the attribute is missing)" if version is None else ""
        raise UnsupportedFmu(f"{path}: fmiVersion={version}{missing}; only FMI 2.0 and 3.0 are supported")
    fmi3 = version.startswith("3.")
    problems = _xml_problems(root, fmi3)
    md = None
    try:
        md = _fmpy_read(xml)
    except Exception as exc:
        if not problems:
            raise FmuValidationError(f"{where} is invalid", [f"{type(exc).__name__}: {exc}"]) from None
    warnings = _semantic_problems(md) if md is not None else []
    if problems:
        raise FmuValidationError(f"{where} is invalid ({len(problems)} problem{'s' * (len(problems) > 1)})",
                                 problems)
    names = [i.filename for i in infos] if infos is not None else _folder_names(path)
    bundle, bundle_hash = _bundle(names)
    return _description_class()(**{a.name: getattr(md, a.name) for a in _attrs_fields(md)}, source=str(path),
                                bundle=bundle, bundle_hash=bundle_hash,
                                pythonfmu=_pythonfmu_version(path, names, root), warnings=warnings)


_DESCRIPTION_CLASS = None


def _attrs_fields(md):
    import attrs

    return [a for a in attrs.fields(type(md)) if a.init]


def _description_class():
    """fmpy's ModelDescription (a slotted attrs class) with our fields: ``source``, ``bundle``, ``bundle_hash``
    and ``pythonfmu``."""
    global _DESCRIPTION_CLASS
    if _DESCRIPTION_CLASS is None:
        import attrs
        from fmpy.model_description import ModelDescription

        @attrs.define(eq=False)
        class Description(ModelDescription):
            source: str | None = attrs.field(default=None, repr=False)
            bundle: str | None = attrs.field(default=None, repr=False)
            bundle_hash: str | None = attrs.field(default=None, repr=False)
            pythonfmu: str | None = attrs.field(default=None, repr=False)
            warnings: list = attrs.field(factory=list, repr=False)

        _DESCRIPTION_CLASS = Description
    return _DESCRIPTION_CLASS


def _folder_names(path: Path) -> list[str]:
    if not path.is_dir():
        return []
    return [p.relative_to(path).as_posix() for p in path.rglob("*")]


_BUNDLE = re.compile(r"^resources/(eecosim_\w+?_([0-9a-f]{12,64}))/__init__\.py$")


def _bundle(names: list[str]) -> tuple[str | None, str | None]:
    for n in names:
        m = _BUNDLE.match(n)
        if m:
            return m.group(1), m.group(2)
    return None, None


def _pythonfmu_version(path: Path, names: list[str], root) -> str | None:
    tool = root.get("generationTool") or ""
    m = re.match(r"PythonFMU\s+(\S+)", tool, re.I)
    if m:
        return m.group(1)
    if "resources/slavemodule.txt" in names:
        return "unknown"
    return None


# ------------------------------------------------------------------------------------------------ binaries
def _platform(fmi3: bool) -> tuple[str, str]:
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    return (platform_tuple if fmi3 else platform), sharedLibraryExtension


def _binary_problem(path, names: list[str], plat: str, model_identifier: str, ext: str, has_sources: bool):
    """None if ``binaries/<plat>/<id><ext>`` is among ``names``, else the exception to raise."""
    want = f"binaries/{plat}/{model_identifier}{ext}"
    if want in names:
        return None
    platforms = sorted({n.split("/")[1] for n in names
                        if n.startswith("binaries/") and n.count("/") >= 2 and not n.endswith("/")})
    here = sorted(n for n in names if n.startswith(f"binaries/{plat}/") and not n.endswith("/"))
    if here:
        return FmuLoadError(f"{path}: expected {want} (modelIdentifier {model_identifier!r}) but "
                            f"binaries/{plat}/ holds {', '.join(repr(h) for h in here)}; the binary must be named "
                            f"after the modelIdentifier")
    src = (" It carries sources/ (a source-code FMU): compile a binary for this platform first (e.g. "
           "fmpy.util.compile_platform_binary)." if has_sources else "")
    found = ", ".join(platforms) if platforms else "none"
    return UnsupportedFmu(f"{path}: no binary for this platform: requires {want} (platform {plat}); "
                          f"platforms found in binaries/: {found}.{src}")


def check_binary(path: str | Path, unzipdir: str | Path, model_identifier: str, fmi3: bool = False) -> Path:
    """The shared library for this platform in the extracted FMU; UnsupportedFmu (no binary for this platform,
    listing the platforms found) or FmuLoadError (named differently from the modelIdentifier, or a Python
    package clashing with one already imported in this process) otherwise. Nothing is loaded."""
    plat, ext = _platform(fmi3)
    root = Path(unzipdir)
    lib = root / "binaries" / plat / (model_identifier + ext)
    if not lib.is_file():
        names = _folder_names(root)
        problem = _binary_problem(path, names, plat, model_identifier, ext, (root / "sources").is_dir())
        raise problem or UnsupportedFmu(f"{path}: {lib} is not a file")
    if (root / "resources" / "slavemodule.txt").is_file():
        _prepare_for_pythonfmu()
        claim_python_packages(path, python_packages(root))
    _remember(root)
    return lib


def _prepare_for_pythonfmu() -> None:
    """Before a PythonFMU FMU is instantiated in this process: import the host's own ``pythonfmu`` if it has one
    (else the FMU's ``from pythonfmu import ...`` imports the copy embedded in its resources/, from a temporary
    folder that is removed when the FMU is freed: later imports of its submodules fail, and a FmuBuilder used
    afterwards in this process builds FMUs without binaries, silently), and drop from ``sys.path`` the
    ``resources`` folders of removed extractions (PythonFMU inserts one per instance and never removes it)."""
    if "pythonfmu" not in sys.modules:
        try:
            import pythonfmu  # noqa: F401
        except ImportError:
            pass
    stale = [p for p in sys.path if isinstance(p, str) and p.endswith(os.sep + "resources")
             and Path(p).parent.name.startswith(TEMP_PREFIX) and not os.path.isdir(p)]
    for p in stale:
        while p in sys.path:
            sys.path.remove(p)
        sys.path_importer_cache.pop(p, None)


# ---------------------------------------------------------------------- ELF headers (hints without loading)
_ELF_MACHINES = {3: "i386", 8: "mips", 20: "ppc", 21: "ppc64", 22: "s390x", 40: "arm", 62: "x86_64",
                 183: "aarch64", 243: "riscv64", 258: "loongarch64"}
_HOST_MACHINE = {"x86_64": 62, "amd64": 62, "i386": 3, "i686": 3, "aarch64": 183, "arm64": 183, "armv7l": 40,
                 "ppc64le": 21, "ppc64": 21, "s390x": 22, "riscv64": 243}


def binary_mismatch(head: bytes) -> str:
    """Why the library whose first bytes are ``head`` cannot load on this host ('' if it looks loadable or the
    host is not an ELF platform)."""
    if not sys.platform.startswith("linux"):
        return ""
    if not head.startswith(b"\x7fELF"):
        kind = ("a Windows DLL" if head.startswith(b"MZ") else "a macOS library" if head[:4] in (
            b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe", b"\xca\xfe\xba\xbe") else "not a shared library")
        return f"the file is {kind} (it starts with {head[:8]!r}), not an ELF shared library"
    if len(head) < 20:
        return "the file is a truncated ELF header"
    bits = {1: 32, 2: 64}.get(head[4], 0)
    order = "<" if head[5] == 1 else ">"
    machine = struct.unpack_from(order + "H", head, 18)[0]
    host_bits = 64 if sys.maxsize > 2 ** 32 else 32
    host_machine = _HOST_MACHINE.get(_host.machine().lower())
    name = _ELF_MACHINES.get(machine, f"machine {machine}")
    if host_machine is not None and machine != host_machine:
        return f"the library is built for {name} ({bits}-bit), this host is {_host.machine()}"
    if bits and bits != host_bits:
        return f"the library is {bits}-bit, this Python is {host_bits}-bit"
    return ""


def _libpython() -> str:
    libdir, lib = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    if libdir and lib:
        return str(Path(libdir) / lib)
    return f"libpython{sys.version_info.major}.{sys.version_info.minor}.so"


# What check_binary found out about an extracted FMU, for load_error: the library may be gone by the time the
# load has failed (FmuSlave removes its folder first), and fmpy leaves the process in the library's folder when
# dlopen fails (fmi1._FMU.__init__ calls os.chdir(library_dir) and changes back only on success).
_NOTES_MAX = 32
_NOTES: collections.OrderedDict[str, dict] = collections.OrderedDict()
_NOTES_LOCK = threading.Lock()


def _binary_notes(root: Path) -> dict:
    """Hints about the libraries of the extracted FMU at ``root`` (ELF mismatches, PythonFMU version)."""
    hints, own = [], set()
    for plat in sorted({_platform(False)[0], _platform(True)[0]}):
        d = root / "binaries" / plat
        for lib in sorted(d.glob("*" + _platform(False)[1])) if d.is_dir() else []:
            own.add(lib.name)
            try:
                with open(lib, "rb") as f:
                    why = binary_mismatch(f.read(64))
            except OSError:
                why = ""
            if why:
                hints.append(f"{lib.relative_to(root).as_posix()}: {why}")
    pyfmu = None
    if (root / "resources" / "slavemodule.txt").is_file():
        pyfmu = "?"
        try:
            mv = re.search(r"__version__\s*=\s*['\"]([^'\"]+)",
                           (root / "resources" / "pythonfmu" / "_version.py").read_text())
            pyfmu = mv.group(1) if mv else "?"
        except OSError:
            pass
    return {"hints": hints, "own": own, "pythonfmu": pyfmu}


def _remember(root: Path) -> None:
    try:
        cwd = os.getcwd()
    except OSError:
        cwd = None
    note = _binary_notes(root)
    note["cwd"] = cwd
    with _NOTES_LOCK:
        _NOTES[str(root)] = note
        while len(_NOTES) > _NOTES_MAX:
            _NOTES.popitem(last=False)


def _restore_cwd(root: Path | None, note: dict | None) -> None:
    """Back to the working directory of before the load if fmpy left the process inside the FMU's folder."""
    try:
        cwd = os.getcwd()
    except OSError:                  # the folder fmpy left us in was removed
        cwd = None
    inside = cwd is not None and root is not None and (cwd == str(root) or cwd.startswith(str(root) + os.sep))
    if cwd is None or inside:
        for target in ((note or {}).get("cwd"), str(Path.home()), "/"):
            if target:
                try:
                    os.chdir(target)
                    return
                except OSError:
                    continue


def load_error(path: str | Path, instance: str, exc: BaseException, unzipdir: str | Path | None = None) \
        -> FmuLoadError:
    """The FmuLoadError for a binary that failed to load (or instantiate): the loader's message plus a hint
    (wrong architecture, not a shared library, a missing dependency, what a PythonFMU FMU needs). Also puts the
    process back into its working directory if fmpy's failed load left it inside the FMU's folder."""
    root = Path(unzipdir) if unzipdir else None
    with _NOTES_LOCK:
        note = _NOTES.pop(str(root), None) if root is not None else None
    _restore_cwd(root, note)
    if root is not None and root.is_dir():
        note = {**_binary_notes(root), "cwd": (note or {}).get("cwd")}
    note = note or {"hints": [], "own": set(), "pythonfmu": None}
    hints = list(note["hints"])
    text = str(exc)
    m = re.search(r"(?:^|[\s/:])(lib[\w.+-]+\.so[\w.]*): cannot open shared object file", text)
    if m and "python" not in m.group(1) and m.group(1) not in note["own"] and not hints:
        hints.append(f"a library the binary needs ({m.group(1)}) is not found: install it or add its folder to "
                     f"LD_LIBRARY_PATH (`ldd` on the binary lists what is missing)")
    pyfmu = note["pythonfmu"]
    if pyfmu is not None or "libpython" in text:
        what = f"a PythonFMU {pyfmu} FMU" if pyfmu else "the binary needs libpython"
        built = _build_info(root)
        if built:
            what += f" built with Python {built.get('python')} (pythonfmu {built.get('pythonfmu')})"
        hints.append(f"{what}: its binary runs the Python code in resources/ in the host's interpreter and needs "
                     f"libpython3 (this process: Python {_host.python_version()}, {_libpython()}); in a host "
                     f"that is not Python, load it with LD_PRELOAD={_libpython()}")
    hint = ("; hint: " + "; ".join(hints)) if hints else ""
    return FmuLoadError(f"cannot load the binary of {path} (instance {instance!r}): {type(exc).__name__}: "
                        f"{exc}{hint}")


def _build_info(root: Path | None) -> dict | None:
    """fmus/build.py's build record (``resources/<bundle>/eecosim_build.json``) of an extracted FMU, if any."""
    if root is None:
        return None
    for f in sorted((root / "resources").glob("*/eecosim_build.json")):
        try:
            return json.loads(f.read_text())
        except (OSError, ValueError):
            return None
    return None


# ------------------------------------------------------------------- Python packages of PythonFMU FMUs
_PACKAGES_LOCK = threading.Lock()
_PACKAGES: dict[str, tuple[str, str]] = {}    # top-level module name -> (sha256 of its files, FMU path)


def python_packages(unzipdir: str | Path) -> dict[str, str]:
    """The importable top-level modules/packages a PythonFMU FMU carries in ``resources/`` -> sha256 of their
    files, the entry module (``slavemodule.txt``) included: PythonFMU imports it by name, so a second FMU whose
    entry module has the same name gets the first one's class. The embedded ``pythonfmu`` copy is left out (the
    host's is used either way). Empty for FMUs that are not PythonFMU's."""
    res = Path(unzipdir) / "resources"
    if not (res / "slavemodule.txt").is_file():
        return {}
    skip = {"pythonfmu"}
    out = {}
    for p in sorted(res.iterdir()):
        if p.is_dir() and (p / "__init__.py").is_file() and p.name not in skip:
            out[p.name] = _folder_digest(p)
        elif p.is_file() and p.suffix == ".py" and p.stem not in skip:
            out[p.stem] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def claim_python_packages(path: str | Path, packages: dict[str, str]) -> None:
    """Record that the FMU at ``path`` will import ``packages`` (name -> sha256) into this process; FmuLoadError
    naming both hashes if another FMU loaded in this process (instantiated or not yet) uses a different module of
    the same name, or the host itself imported a module of that name: PythonFMU would give this FMU that code
    instead (it imports by name into the shared ``sys.modules``), a silent mix of code versions."""
    with _PACKAGES_LOCK:
        for name, digest in packages.items():
            problem = _package_conflict(path, name, digest)
            if problem:
                raise FmuLoadError(problem)
        for name, digest in packages.items():
            _PACKAGES.setdefault(name, (digest, str(path)))


def _folder_digest(folder: Path) -> str:
    """sha256 over a package folder's files (relative '/' paths in sorted order, then content; no __pycache__)."""
    files = sorted((f.relative_to(folder).as_posix(), f) for f in folder.rglob("*")
                   if f.is_file() and "__pycache__" not in f.relative_to(folder).parts)
    h = hashlib.sha256()
    for rel, f in files:
        h.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _module_digest(module) -> str | None:
    """sha256 of an imported module's file, or of its package folder (as :func:`python_packages` computes it)."""
    f = getattr(module, "__file__", None)
    try:
        if not f:
            return None
        p = Path(f)
        if p.name != "__init__.py":
            return hashlib.sha256(p.read_bytes()).hexdigest()
        if not p.is_file():
            return None
        return _folder_digest(p.parent)
    except OSError:
        return None


_CONTENT_NAMED = re.compile(r"_[0-9a-f]{12}$")   # module names that carry their source hash (fmus/build.py)


def _package_conflict(path, name: str, digest: str) -> str:
    """Why the FMU at ``path`` cannot import its module ``name`` (sha256 ``digest``) here ('' if it can)."""
    prev = _PACKAGES.get(name)
    if prev is None:
        if name not in sys.modules:
            return ""                # not imported yet
        have = _module_digest(sys.modules[name])
        if have == digest:
            return ""                # the host imported the very same code
        if have is None and _CONTENT_NAMED.search(name):
            # its file is gone (another in-process host, e.g. libcosim, extracted the FMU and removed the folder);
            # fmus/build.py names modules after their source hash, so the same name is the same code
            return ""
        where = getattr(sys.modules[name], "__file__", None) or "?"
        return (f"{path}: its Python module {name!r} (sha256 {digest[:12]}) would be shadowed by the module "
                f"{name!r} this process already imported from {where}; PythonFMU shares sys.modules with the "
                f"host, so the FMU would silently run that code. Load it in a separate process or rename the "
                f"module")
    if prev[0] != digest:
        return (f"{path}: its Python module {name!r} (sha256 {digest[:12]}) differs from the module of the same "
                f"name that {prev[1]} (sha256 {prev[0][:12]}) brought into this process; PythonFMU imports by "
                f"name into the shared sys.modules, so this FMU would silently run the other's code. Load it in a "
                f"separate process, or rebuild the FMUs so the names differ (fmus/build.py names its bundle "
                f"after the source hash)")
    return ""


# ------------------------------------------------------------------------------------------------ preflight
@dataclass
class FmuInfo:
    """What :func:`preflight_fmu` found out about an FMU without extracting or loading it (JSON-able with
    :meth:`to_dict`; ``model_description`` is left out)."""

    path: str
    sha256: str
    size: int
    entries: int
    unpacked_bytes: int
    fmi_version: str
    model_name: str
    guid: str | None
    generation_tool: str | None
    interface: str                 # "CoSimulation" (preferred) or "ModelExchange" (integrated by harness.engine.slaves.me)
    interfaces: list[str]
    model_identifier: str
    platform: str
    platforms: list[str]
    binary: str
    pythonfmu: str | None = None   # PythonFMU version, None if not a PythonFMU FMU
    slave_module: str | None = None
    bundle: str | None = None      # eecosim_<Name>_<hash> package our build bundles
    bundle_hash: str | None = None
    python_packages: dict[str, str] = field(default_factory=dict)
    manifest: dict | None = None   # this FMU's entry in a manifest.json next to it, if any
    warnings: list[str] = field(default_factory=list)
    model_description: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        return {f.name: copy.deepcopy(getattr(self, f.name)) for f in fields(self) if f.name != "model_description"}


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_COPY_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def preflight_fmu(path: str | Path, *, crc: bool = True) -> FmuInfo:
    """Every check that does not need the binary loaded, from the archive alone (nothing is extracted): archive
    safety, CRCs of all entries (``crc``), modelDescription.xml, FMI version, a supported interface
    (co-simulation, or FMI 2.0 Model Exchange), the binary for this platform by name and its ELF header, the
    Python packages of a PythonFMU FMU (clashes with packages imported in this process), a lint of PythonFMU
    ``do_step`` methods, and a manifest.json next to the FMU. Raises FmuLoadError or a subclass naming the file;
    returns :class:`FmuInfo` (its ``warnings`` list what is suspicious but loads)."""
    path = Path(path)
    infos = check_archive(path)
    if crc:
        verify_crc(path, infos)
    names = [i.filename for i in infos]
    with zipfile.ZipFile(path) as zf:
        xml = _read_member(zf, zf.getinfo(MODEL_DESCRIPTION), path, FmuLoadError)
        md = _describe(path, xml, infos)
        fmi3 = str(md.fmiVersion).startswith("3.")
        interfaces = [n for n, i in (("CoSimulation", md.coSimulation), ("ModelExchange", md.modelExchange))
                      if i is not None]
        if md.coSimulation is not None:
            kind, iface = "CoSimulation", md.coSimulation
        elif md.modelExchange is not None and not fmi3:
            kind, iface = "ModelExchange", md.modelExchange
        elif md.modelExchange is not None:
            raise UnsupportedFmu(f"{path} is ModelExchange-only and FMI 3.0: FMI 3.0 Model Exchange is not "
                                 f"supported (FMI 2.0 Model Exchange and FMI 2.0/3.0 co-simulation are)")
        else:
            raise UnsupportedFmu(f"{path} offers neither co-simulation nor Model Exchange "
                                 f"(interfaces found: {', '.join(interfaces) or 'none'})")
        plat, ext = _platform(fmi3)
        problem = _binary_problem(path, names, plat, iface.modelIdentifier, ext,
                                  any(n.startswith("sources/") for n in names))
        if problem is not None:
            raise problem
        binary = f"binaries/{plat}/{iface.modelIdentifier}{ext}"
        with zf.open(binary) as f:
            why = binary_mismatch(f.read(64))
        if why:
            raise FmuLoadError(f"{path}: {binary} cannot load on this host: {why}")
        slave_module, packages, warnings = None, {}, []
        if "resources/slavemodule.txt" in names:
            slave_module = zf.read("resources/slavemodule.txt").decode("utf-8", "replace").strip() or None
            packages = _zip_python_packages(zf, names, slave_module)
            warnings += _lint_pythonfmu(zf, names)
    _check_packages(path, packages)
    platforms = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2
                        and not n.endswith("/")})
    info = FmuInfo(path=str(path), sha256=_file_sha256(path), size=path.stat().st_size, entries=len(infos),
                   unpacked_bytes=sum(i.file_size for i in infos), fmi_version=md.fmiVersion,
                   model_name=md.modelName, guid=md.guid, generation_tool=md.generationTool, interface=kind,
                   interfaces=interfaces, model_identifier=iface.modelIdentifier, platform=plat,
                   platforms=platforms, binary=binary, pythonfmu=md.pythonfmu, slave_module=slave_module,
                   bundle=md.bundle, bundle_hash=md.bundle_hash, python_packages=packages,
                   warnings=list(md.warnings) + warnings,
                   model_description=md)
    _check_manifest(path, info)
    return info


def _zip_python_packages(zf: zipfile.ZipFile, names: list[str], slave_module: str | None) -> dict[str, str]:
    """:func:`python_packages` from the zip (same digests as from the extracted folder)."""
    skip = {"pythonfmu"}
    groups: dict[str, list[str]] = {}
    singles: dict[str, str] = {}
    for n in sorted(names):
        if not n.startswith("resources/") or n.endswith("/") or "__pycache__" in n.split("/"):
            continue
        rest = n[len("resources/"):]
        top, _, sub = rest.partition("/")
        if sub:
            groups.setdefault(top, []).append(n)
        elif top.endswith(".py"):
            singles[top[:-3]] = n
    out = {}
    for top, members in groups.items():
        if top in skip or f"resources/{top}/__init__.py" not in members:
            continue
        h = hashlib.sha256()
        for n in sorted(members, key=lambda m: m[len(f"resources/{top}/"):]):
            h.update(n[len(f"resources/{top}/"):].encode() + b"\0" + zf.read(n) + b"\0")
        out[top] = h.hexdigest()
    for stem, n in singles.items():
        if stem not in skip:
            out[stem] = hashlib.sha256(zf.read(n)).hexdigest()
    return dict(sorted(out.items()))


def _check_packages(path, packages: dict[str, str]) -> None:
    """The checks of :func:`claim_python_packages`, recording nothing (preflight loads nothing)."""
    with _PACKAGES_LOCK:
        for name, digest in packages.items():
            problem = _package_conflict(path, name, digest)
            if problem:
                raise FmuLoadError(problem)


def _check_manifest(path: Path, info: FmuInfo) -> None:
    import json

    mf = path.parent / "manifest.json"
    try:
        manifest = json.loads(mf.read_text())
    except (OSError, ValueError):
        return
    entry = next((e for e in (manifest.get("fmus") or {}).values()
                  if isinstance(e, dict) and e.get("file") == path.name), None)
    if entry is None:
        return
    info.manifest = {k: entry.get(k) for k in ("file", "sha256", "source_hash")}
    if entry.get("sha256") and entry["sha256"] != info.sha256:
        info.warnings.append(f"stale FMU: {mf} records sha256 {entry['sha256'][:12]} for {path.name}, the file "
                             f"has {info.sha256[:12]}")
    src = entry.get("source_hash") or ""
    if info.bundle_hash and src and not src.startswith(info.bundle_hash):
        info.warnings.append(f"stale FMU: {mf} records source hash {src[:12]}, the FMU bundles "
                             f"{info.bundle_hash[:12]}")


# ---------------------------------------------------------------------------------------- PythonFMU lint
def _falls_through(body: list) -> bool:
    """Whether execution can reach the end of the statement list ``body`` (conservative: True when unsure)."""
    if not body:
        return True
    last = body[-1]
    if isinstance(last, (ast.Return, ast.Raise)):
        return False
    if isinstance(last, ast.If):
        return _falls_through(last.body) or _falls_through(last.orelse)
    if isinstance(last, ast.Try) or type(last).__name__ == "TryStar":
        if last.finalbody and not _falls_through(last.finalbody):
            return False
        main = _falls_through(last.body) and (not last.orelse or _falls_through(last.orelse))
        return main or any(_falls_through(h.body) for h in last.handlers)
    if isinstance(last, ast.With):
        return _falls_through(last.body)
    if isinstance(last, ast.While) and isinstance(last.test, ast.Constant) and last.test.value is True:
        return any(isinstance(n, ast.Break) for n in ast.walk(last))
    return True


def _lint_pythonfmu(zf: zipfile.ZipFile, names: list[str]) -> list[str]:
    """Warnings about ``do_step`` methods that may return None: PythonFMU treats a falsy return as 'terminate'
    (fmi2Discard, wantsToTerminate), not as success."""
    out = []
    for n in sorted(names):
        if not (n.startswith("resources/") and n.endswith(".py")) or n.startswith("resources/pythonfmu/"):
            continue
        try:
            tree = ast.parse(zf.read(n), filename=n)
        except (SyntaxError, ValueError) as exc:
            out.append(f"{n}: cannot be parsed by this Python ({_host.python_version()}): {exc}")
            continue
        for cls in (c for c in ast.walk(tree) if isinstance(c, ast.ClassDef)):
            for fn in cls.body:
                if not (isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)) and fn.name == "do_step"):
                    continue
                where = f"{n} line {fn.lineno}: {cls.name}.do_step"
                bare = [r.lineno for r in ast.walk(fn) if isinstance(r, ast.Return) and (
                    r.value is None or (isinstance(r.value, ast.Constant) and r.value.value is None))]
                if bare:
                    out.append(f"{where} returns None (line {', '.join(map(str, bare))}); PythonFMU treats that "
                               f"as 'terminate the simulation' - did you forget `return True`?")
                if _falls_through(fn.body):
                    out.append(f"{where} can end without a return statement (returns None: PythonFMU treats "
                               f"that as 'terminate the simulation') - did you forget `return True`?")
    return out


def check_fmu(path: str | Path) -> None:
    """Preflight check of one FMU (file or extracted folder) without loading its binary: the archive is safe,
    modelDescription.xml reads, and the binary for this platform is where ``modelIdentifier`` says. Raises the
    loader's errors (:class:`harness.engine.errors.FmuLoadError` and subclasses) naming the file."""
    path = Path(path)
    names = None
    if not path.is_dir():
        names = {i.filename for i in check_archive(path)}
    md = read_description(path)
    kind = md.coSimulation or md.modelExchange
    if kind is None:
        raise UnsupportedFmu(f"{path}: neither co-simulation nor Model Exchange")
    plat, ext = _platform(str(md.fmiVersion).startswith("3"))
    want = f"binaries/{plat}/{kind.modelIdentifier}{ext}"
    have = (path / want).is_file() if names is None else want in names
    if not have:
        found = sorted({n.split("/")[1] for n in (names or []) if n.startswith("binaries/") and n.count("/") >= 2})
        raise UnsupportedFmu(f"{path}: no {want} (platforms in the FMU: {', '.join(found) or 'none'})")
