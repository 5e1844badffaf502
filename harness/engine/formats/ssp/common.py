"""What SSP import and export share: namespaces, the archive checks and extraction, XML helpers."""

from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import tempfile
import threading
import zipfile
from pathlib import Path
from typing import Any

from lxml import etree

from eecosim.engine.errors import SystemFileError
from eecosim.engine.privatedirs import private_dir
from eecosim.engine.loader import check_zip, safe_extract

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"

SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"

SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"

EECOSIM_NS = "urn:eecosim:ssp:cosim:1"

ANNOTATION_TYPE = "org.eecosim.cosim"

SSD_ENTRY = "SystemStructure.ssd"

FMU_MIME = "application/x-fmu-sharedlibrary"

SSV_MIME = "application/x-ssp-parameter-set"

NSMAP = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "ec": EECOSIM_NS}

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "inout")

_TYPE_TO_SSC = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer", "Int8": "Integer",
                "UInt8": "Integer", "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer",
                "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer", "Boolean": "Boolean",
                "String": "String"}

_XML_BAD_CHARS = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")

_INT32 = (-2 ** 31, 2 ** 31 - 1)

PARAMETER_SET = "initialValues"   # name of the inline parameter sets save_ssp writes


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def check_ssp_archive(path: str | Path) -> list[zipfile.ZipInfo]:
    """The entries of the ``.ssp`` zip at ``path`` after every safety check (:func:`eecosim.engine.loader.check_zip`,
    the same checks and limits as for FMUs).

    Raises SystemFileError naming the archive and the offending entry for absolute paths, ``..`` components,
    backslashes, symbolic links and other special files, encrypted entries, duplicate names (compared after
    dropping ``.`` components and case folding), zip bombs, and for a file that is not a zip at all.
    """
    return check_zip(path, what="SSP", error=SystemFileError)


_ROOT_LOCK = threading.Lock()

_PRIVATE_ROOT: Path | None = None


def _private_root() -> Path:
    """This process's private extraction folder (created 0700 on first use, removed at exit)."""
    global _PRIVATE_ROOT
    with _ROOT_LOCK:
        if _PRIVATE_ROOT is None or not _PRIVATE_ROOT.is_dir():
            _PRIVATE_ROOT = Path(private_dir("eecosim-ssp-"))
        return _PRIVATE_ROOT


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def extract_ssp(path: str | Path, extract_dir: str | Path | None = None) -> Path:
    """Check (:func:`check_ssp_archive`) and extract the ``.ssp`` at ``path``; returns the folder it is in.

    The folder is ``<root>/<sha256 of the archive>[:32]``, ``<root>`` being ``extract_dir`` or this process's
    private temporary folder; an archive with the same content already extracted there is reused.
    """
    path = Path(path)
    infos = check_ssp_archive(path)
    root = Path(extract_dir) if extract_dir is not None else _private_root()
    root.mkdir(parents=True, exist_ok=True)
    dest = root / _file_digest(path)[:32]
    if dest.is_dir():
        return dest
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=root))
    try:
        safe_extract(path, infos, staging, error=SystemFileError)
        try:
            os.rename(staging, dest)
        except OSError:
            if not dest.is_dir():
                raise
            shutil.rmtree(staging, ignore_errors=True)  # extracted concurrently by another thread: use theirs
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return dest


def _parse_xml(data: bytes, where: str) -> etree._Element:
    """Parse untrusted XML with eecosim.engine.loader's hardened parser: a DOCTYPE or ENTITY declaration is refused, no
    entity is expanded, nothing is fetched; SystemFileError with line and column otherwise."""
    from eecosim.engine.errors import FmuValidationError
    from eecosim.engine.loader import parse_xml

    try:
        return parse_xml(data, where)
    except FmuValidationError as exc:
        raise SystemFileError(str(exc).replace(" is not well-formed XML", ": not well-formed XML")) from None


def _local(el: etree._Element) -> str:
    return etree.QName(el).localname if isinstance(el.tag, str) else ""


def _ns(el: etree._Element) -> str | None:
    return etree.QName(el).namespace if isinstance(el.tag, str) else None


def _children(el: etree._Element) -> list[etree._Element]:
    return [c for c in el if isinstance(c.tag, str)]


def _fmt_float(v: float) -> str:
    """A float as xs:double text that reads back to the same float."""
    v = float(v)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "INF" if v > 0 else "-INF"
    return repr(v)


def _parse_float(text: str | None, where: str) -> float:
    t = (text or "").strip()
    try:
        return float({"INF": "inf", "-INF": "-inf", "+INF": "inf"}.get(t, t))
    except ValueError:
        raise SystemFileError(f"{where}: expected a number, got {text!r}") from None


def _parse_int(text: str | None, where: str) -> int:
    try:
        return int((text or "").strip())
    except ValueError:
        raise SystemFileError(f"{where}: expected an integer, got {text!r}") from None


def _parse_bool(text: str | None, where: str) -> bool:
    t = (text or "").strip()
    if t in ("true", "1"):
        return True
    if t in ("false", "0"):
        return False
    raise SystemFileError(f"{where}: expected a boolean (true/false/1/0), got {text!r}")


def _text(value: Any, what: str) -> str:
    s = str(value)
    bad = _XML_BAD_CHARS.search(s)
    if bad:
        raise SystemFileError(f"{what}: {value!r} contains the character {bad.group()!r}, which XML 1.0 cannot hold")
    return s


def _sub(parent: etree._Element, ns: str, tag: str, **attrs: Any) -> etree._Element:
    el = etree.SubElement(parent, _q(ns, tag))
    for k, v in attrs.items():
        if v is not None:
            el.set(k, _text(v, f"attribute {k} of {tag}"))
    return el


def _annotation(parent: etree._Element, content_tag: str) -> etree._Element:
    """Append ``ssd:Annotations/ssc:Annotation[type=org.eecosim.cosim]/ec:<content_tag>``; returns the latter."""
    anns = _sub(parent, SSD_NS, "Annotations")
    ann = _sub(anns, SSC_NS, "Annotation", type=ANNOTATION_TYPE)
    return _sub(ann, EECOSIM_NS, content_tag)


def _read_annotation(parent: etree._Element, content_tag: str, allowed: set[str],
                     where: str) -> etree._Element | None:
    """Our annotation's content element under ``parent`` (None if there is none); checks tag and attributes."""
    found = [a for a in parent.findall("ssd:Annotations/ssc:Annotation", NSMAP)
             if (a.get("type") or "").strip() == ANNOTATION_TYPE]
    if not found:
        return None
    if len(found) > 1:
        raise SystemFileError(f"{where}: more than one {ANNOTATION_TYPE!r} annotation")
    content = _children(found[0])
    if len(content) != 1 or content[0].tag != _q(EECOSIM_NS, content_tag):
        raise SystemFileError(f"{where}: the {ANNOTATION_TYPE!r} annotation must hold one element "
                              f"{{{EECOSIM_NS}}}{content_tag}, found {[c.tag for c in content]}")
    el = content[0]
    extra = set(el.attrib) - allowed
    if extra:
        raise SystemFileError(f"{where}: unknown attributes in the {ANNOTATION_TYPE!r} annotation: "
                              f"{', '.join(sorted(extra))} (allowed: {', '.join(sorted(allowed))})")
    return el
