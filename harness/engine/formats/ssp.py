"""SSP 1.0 import and export: a :class:`~harness.engine.system.System` as an ``.ssp`` archive or a bare ``.ssd`` file.

An ``.ssp`` is a zip holding ``SystemStructure.ssd`` (XML, SSP 1.0 namespaces, ``version="1.0"``) and the FMUs
under ``resources/``. The mapping:

===============================================  ===============================================================
SSP 1.0                                          System
===============================================  ===============================================================
``ssd:System/@name``                             ``System.name``
``ssd:Elements/ssd:Component`` (``@source``)     ``Component`` (``fmu`` = the FMU file the source resolves to)
``ssd:Connections/ssd:Connection``               ``Connection`` (start/end element and connector; the data flows
                                                 from the ``output`` to the ``input`` connector)
``ssd:ParameterBindings`` with inline            ``Component.parameters`` (Real -> float, Integer -> int,
``ssv:ParameterSet`` or a referenced ``.ssv``    Boolean -> bool, String -> str); system-level bindings name
                                                 parameters ``"component.variable"`` (or use ``@prefix``)
``ssd:DefaultExperiment/@startTime, @stopTime``  ``System.start_time``, ``System.stop_time`` [s]
===============================================  ===============================================================

SSP 1.0 has no standard place for the co-simulation master's settings, so they travel in ``ssc:Annotation``
elements of type :data:`ANNOTATION_TYPE` (``"org.eecosim.cosim"``) holding one element in the
:data:`EECOSIM_NS` namespace; tools that do not know the type ignore them::

    <ssd:System name="fig5">                                    (in ssd:System/ssd:Annotations)
      <ssc:Annotation type="org.eecosim.cosim">
        <ec:System step="0.001" algorithm="gauss-seidel" extrapolation="0" coupling="sampled">  (early_return="false": off)
          <ec:Order><ec:Element name="ee"/><ec:Element name="robot"/></ec:Order>
          <ec:Adaptive tolerance="1e-06" min_step="1e-06"><ec:Watch signal="ee.sensor"/></ec:Adaptive>
          <ec:Record interval="0.0001"><ec:Variables><ec:Variable name="robot.x_r"/></ec:Variables></ec:Record>
        </ec:System>
    <ec:Connection extrapolation="1" coupling="averaged" derivative="robot.v_r" average="x_r_avg"/>
    <ec:Component step="0.002"/>                              (per connection / per component)

All durations (``step``, ``tolerance``, ``min_step``, ``interval``, start/stop time) are in seconds. A third-party
SSP without the annotation loads with the defaults of :class:`System` as long as the communication step is given
(``load_ssp(path, step=...)``).

Archives are checked before anything is extracted and refused, not sanitised, when an entry has an absolute path,
a ``..`` component, is a symbolic link or other special file, is encrypted, or duplicates another entry's name
(also after case folding); limits on size and compression ratio guard against zip bombs. These are the checks
:mod:`harness.engine.loader` applies to FMUs (one implementation, :func:`harness.engine.loader.check_zip`). They are extracted to a
private folder (mode 0700) under the system temporary directory, one sub-folder per archive content, removed when
the process exits (or into ``extract_dir``, kept).

Not supported (refused with a message naming the file and the entry): nested systems, signal dictionaries,
connections to the system's own connectors, parameter mappings (``.ssm``), non-identity connection
transformations, non-FMU components, Enumeration/Binary parameter values. Units on ``ssv:Real`` values are not
converted: values are passed to the FMU as written.
"""

from __future__ import annotations

import atexit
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
from urllib.parse import quote, unquote, urlsplit
from urllib.request import url2pathname

from lxml import etree

from harness.engine.errors import ConnectionSpecError, SystemFileError
from harness.engine.loader import check_zip, safe_extract
from harness.engine.system import Adaptive, Component, Connection, System

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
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


# ----------------------------------------------------------------------------------------------- archive handling

def check_ssp_archive(path: str | Path) -> list[zipfile.ZipInfo]:
    """The entries of the ``.ssp`` zip at ``path`` after every safety check (:func:`harness.engine.loader.check_zip`,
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
            _PRIVATE_ROOT = Path(tempfile.mkdtemp(prefix="eecosim-ssp-"))
            atexit.register(shutil.rmtree, str(_PRIVATE_ROOT), True)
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


# ------------------------------------------------------------------------------------------------------ XML utils

def _parse_xml(data: bytes, where: str) -> etree._Element:
    """Parse untrusted XML with harness.engine.loader's hardened parser: a DOCTYPE or ENTITY declaration is refused, no
    entity is expanded, nothing is fetched; SystemFileError with line and column otherwise."""
    from harness.engine.errors import FmuValidationError
    from harness.engine.loader import parse_xml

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


# ---------------------------------------------------------------------------------------------------------- import

class _Ctx:
    """Where an SSD came from: file for messages, folder relative sources resolve against, confinement root."""

    def __init__(self, origin: Path, ssd_dir: Path, archive_root: Path | None):
        self.origin, self.ssd_dir, self.archive_root = origin, ssd_dir, archive_root
        self.where = f"{origin}" + (f" ({SSD_ENTRY})" if archive_root is not None else "")

    def resolve(self, uri: str | None, what: str) -> tuple[Path, str]:
        """(existing file the URI names, the text to keep as ``Component.fmu``); SystemFileError otherwise."""
        if not uri or not uri.strip():
            raise SystemFileError(f"{self.where}: {what} has no source")
        uri = uri.strip()
        parts = urlsplit(uri)
        if parts.fragment or parts.query:
            raise SystemFileError(f"{self.where}: {what}: source {uri!r} with a query or fragment is not supported")
        if parts.scheme and len(parts.scheme) > 1:  # one letter = a Windows drive
            if parts.scheme.lower() != "file" or parts.netloc not in ("", "localhost"):
                raise SystemFileError(f"{self.where}: {what}: source {uri!r}: only relative paths and local "
                                      f"file: URIs are supported")
            local = Path(url2pathname(parts.path))
        else:
            local = Path(unquote(uri))
        if local.is_absolute():
            file, keep = local, str(local)
        else:
            file = self.ssd_dir / local
            if self.archive_root is not None:
                base = self.archive_root.resolve()
                if os.path.commonpath([base, file.resolve()]) != str(base):
                    raise SystemFileError(f"{self.where}: {what}: source {uri!r} leaves the archive; refused")
                keep = str(file.resolve())   # absolute path of the extracted copy
            else:
                keep = str(local)            # relative to the .ssd, resolved by System.fmu_path
        if not file.is_file():
            inside = " in the archive" if self.archive_root is not None and not local.is_absolute() else ""
            raise SystemFileError(f"{self.where}: {what}: source {uri!r} not found{inside} (looked for {file})")
        return file, keep


def _parameter_value(p: etree._Element, where: str) -> Any:
    values = _children(p)
    if len(values) != 1 or _ns(values[0]) != SSV_NS:
        raise SystemFileError(f"{where}: expected one ssv:Real/Integer/Boolean/String element")
    v = values[0]
    kind = _local(v)
    what = f"{where} ({kind})"
    if "value" not in v.attrib and kind in ("Real", "Integer", "Boolean", "String"):
        raise SystemFileError(f"{what}: missing the value attribute")
    if kind == "Real":
        return _parse_float(v.get("value"), what)
    if kind == "Integer":
        return _parse_int(v.get("value"), what)
    if kind == "Boolean":
        return _parse_bool(v.get("value"), what)
    if kind == "String":
        return v.get("value")
    raise SystemFileError(f"{what}: parameter values of type {kind} are not supported (Real, Integer, Boolean, "
                          f"String are)")


def _parameter_set(ps: etree._Element, where: str) -> list[tuple[str, Any]]:
    if ps.tag != _q(SSV_NS, "ParameterSet"):
        raise SystemFileError(f"{where}: expected an ssv:ParameterSet ({SSV_NS}), found {ps.tag}")
    out = []
    for p in ps.findall("ssv:Parameters/ssv:Parameter", NSMAP):
        name = p.get("name")
        if not name:
            raise SystemFileError(f"{where}: a parameter without a name")
        out.append((name, _parameter_value(p, f"{where}: parameter {name!r}")))
    return out


def _bindings(el: etree._Element, ctx: _Ctx, what: str) -> list[tuple[str, Any]]:
    """(prefixed name, value) of every parameter bound to ``el``, in file order (later ones override)."""
    out: list[tuple[str, Any]] = []
    for i, b in enumerate(el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NSMAP), 1):
        bw = f"{ctx.where}: {what}, parameter binding {i}"
        btype = b.get("type", SSV_MIME)
        if btype != SSV_MIME:
            raise SystemFileError(f"{bw}: type {btype!r} is not supported (only {SSV_MIME})")
        if b.find("ssd:ParameterMapping", NSMAP) is not None:
            raise SystemFileError(f"{bw}: parameter mappings (ssd:ParameterMapping) are not supported")
        prefix = b.get("prefix", "")
        inline = b.find("ssd:ParameterValues", NSMAP)
        source = b.get("source")
        if source is not None and inline is not None:
            raise SystemFileError(f"{bw}: has both a source and inline ssd:ParameterValues")
        if source is not None:
            if b.get("sourceBase", "SSD") != "SSD":
                raise SystemFileError(f"{bw}: sourceBase {b.get('sourceBase')!r} is not supported (only 'SSD')")
            file, _ = ctx.resolve(source, f"{what}, parameter binding {i}")
            sets = [_parse_xml(file.read_bytes(), f"{ctx.origin}: {source}")]
            bw = f"{ctx.origin}: {source}"
        elif inline is not None:
            sets = _children(inline)
            if len(sets) != 1:
                raise SystemFileError(f"{bw}: ssd:ParameterValues must hold one ssv:ParameterSet")
        else:
            continue
        for name, value in _parameter_set(sets[0], bw):
            out.append((prefix + name, value))
    return out


def _connectors(el: etree._Element, where: str) -> dict[str, str]:
    out = {}
    for c in el.findall("ssd:Connectors/ssd:Connector", NSMAP):
        name, kind = c.get("name"), c.get("kind")
        if not name:
            raise SystemFileError(f"{where}: a connector without a name")
        if kind not in CONNECTOR_KINDS:
            raise SystemFileError(f"{where}: connector {name!r} has kind {kind!r}, not one of {CONNECTOR_KINDS}")
        out[name] = kind
    return out


def _float_attr(el: etree._Element, key: str, where: str) -> float | None:
    return _parse_float(el.get(key), f"{where}: {key}") if key in el.attrib else None


def load_ssp(path: str | Path, step: float | None = None, stop_time: float | None = None, *,
             extract_dir: str | Path | None = None) -> System:
    """Read a system from an SSP 1.0 archive (``.ssp``) or a bare system structure description (``.ssd``).

    ``step`` [s] and ``stop_time`` [s], when given, override the communication step of the eecosim annotation and
    the ``stopTime`` of ``ssd:DefaultExperiment``; a file with neither needs them (SystemFileError naming the file
    otherwise). For an ``.ssp``, the archive is checked and extracted (:func:`extract_ssp`, into ``extract_dir``
    if given) and ``Component.fmu`` is the absolute path of the extracted FMU (relative sources must stay inside the
    archive; absolute paths and ``file:`` URIs name FMUs on this machine); for an ``.ssd``, relative sources are
    kept relative to the ``.ssd``. ``System.source`` is ``path``. The system is validated
    (:meth:`System.validate`); connections naming unknown components raise ConnectionSpecError.
    """
    path = Path(path)
    if not path.is_file():
        raise SystemFileError(f"system file {path} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".ssp":
        root_dir = extract_ssp(path, extract_dir)
        ssd_file = root_dir / SSD_ENTRY
        if not ssd_file.is_file():
            raise SystemFileError(f"{path}: the archive has no {SSD_ENTRY} at its root")
        ctx = _Ctx(path, root_dir, root_dir)
    elif suffix == ".ssd":
        ssd_file = path
        ctx = _Ctx(path, path.parent, None)
    else:
        raise SystemFileError(f"{path}: not an SSP file (expected .ssp or .ssd)")
    root = _parse_xml(ssd_file.read_bytes(), ctx.where)
    return _system_from_ssd(root, ctx, step, stop_time)


def _system_from_ssd(root: etree._Element, ctx: _Ctx, step: float | None, stop_time: float | None) -> System:
    w = ctx.where
    if root.tag != _q(SSD_NS, "SystemStructureDescription"):
        raise SystemFileError(f"{w}: not an SSP 1.0 system structure description: root element is {root.tag}, "
                              f"expected {{{SSD_NS}}}SystemStructureDescription")
    version = root.get("version", "")
    if not re.fullmatch(r"1[.][0-9]+(-.*)?", version):
        raise SystemFileError(f"{w}: SSD version {version!r} is not supported (SSP 1.x)")
    sys_el = root.find("ssd:System", NSMAP)
    if sys_el is None:
        raise SystemFileError(f"{w}: no ssd:System element")
    name = sys_el.get("name") or root.get("name") or ctx.origin.stem

    # components
    comps: list[Component] = []
    kinds: dict[str, dict[str, str]] = {}
    elements = sys_el.find("ssd:Elements", NSMAP)
    for el in (_children(elements) if elements is not None else []):
        tag, cname = _local(el), el.get("name")
        if tag != "Component":
            raise SystemFileError(f"{w}: element {cname!r}: ssd:{tag} is not supported (only ssd:Component; "
                                  f"flatten nested systems)")
        if not cname:
            raise SystemFileError(f"{w}: a component without a name")
        what = f"component {cname!r}"
        ctype = el.get("type", FMU_MIME)
        if ctype != FMU_MIME:
            raise SystemFileError(f"{w}: {what}: type {ctype!r} is not supported (only FMUs, {FMU_MIME})")
        _, fmu = ctx.resolve(el.get("source"), what)
        params = dict(_bindings(el, ctx, what))
        ann = _read_annotation(el, "Component", {"step", "signals"}, f"{w}: {what}")
        cstep = _float_attr(ann, "step", f"{w}: {what}") if ann is not None else None
        signals = {}
        for item in (ann.get("signals") or "").split(";") if ann is not None else []:
            if item.strip():
                key, eq, var = item.partition("=")
                if not eq or not key.strip() or not var.strip():
                    raise SystemFileError(f"{w}: {what}: signals entry {item!r} must read 'name=variable'")
                signals[key.strip()] = var.strip()
        if cname in kinds:
            raise SystemFileError(f"{w}: duplicate component name {cname!r}")
        kinds[cname] = _connectors(el, f"{w}: {what}")
        comps.append(Component(cname, fmu, params, cstep, signals))
    by_name = {c.name: c for c in comps}

    # system-level parameter bindings: names "component.variable", applied over the components' own bindings
    for full, value in _bindings(sys_el, ctx, f"system {name!r}"):
        cname, dot, var = full.partition(".")
        if not dot or not var:
            raise SystemFileError(f"{w}: system parameter {full!r} must be named 'component.variable' (system "
                                  f"connectors are not supported)")
        if cname not in by_name:
            raise ConnectionSpecError(f"{w}: system parameter {full!r} names no component "
                                      f"(components: {', '.join(by_name)})")
        by_name[cname].parameters[var] = value

    dictionaries = sys_el.find("ssd:SignalDictionaries", NSMAP)
    if dictionaries is not None and _children(dictionaries):
        raise SystemFileError(f"{w}: signal dictionaries are not supported")

    # connections
    conns = []
    for c in sys_el.findall("ssd:Connections/ssd:Connection", NSMAP):
        se, sc, ee, ec = (c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        label = f"connection {se}.{sc} -> {ee}.{ec}"
        if not sc or not ec:
            raise SystemFileError(f"{w}: {label}: needs startConnector and endConnector")
        if se is None or ee is None:
            raise ConnectionSpecError(f"{w}: {label}: connections to the system's own connectors are not "
                                      f"supported (connect component to component)")
        for e in (se, ee):
            if e not in by_name:
                raise ConnectionSpecError(f"{w}: {label}: no component named {e!r} "
                                          f"(components: {', '.join(by_name) or 'none'})")
        for e, k in ((se, sc), (ee, ec)):
            if kinds[e] and k not in kinds[e]:
                raise ConnectionSpecError(f"{w}: {label}: component {e!r} declares no connector {k!r} "
                                          f"(connectors: {', '.join(kinds[e])})")
        linear: dict[str, Any] = {}
        for t in _children(c):
            if _ns(t) != SSC_NS:
                continue
            if _local(t) == "LinearTransformation":
                factor = _parse_float(t.get("factor", "1"), f"{w}: {label}: factor")
                offset = _parse_float(t.get("offset", "0"), f"{w}: {label}: offset")
                if factor != 1.0:
                    linear["gain"] = factor
                if offset != 0.0:
                    linear["offset"] = offset
                continue
            raise SystemFileError(f"{w}: {label}: connection transformations (ssc:{_local(t)}) are not supported")
        ks, ke = kinds[se].get(sc), kinds[ee].get(ec)
        sinks, sources = ("input", "parameter"), ("output", "calculatedParameter")
        if (ks in sinks and ke in sinks) or (ks in sources and ke in sources):
            raise ConnectionSpecError(f"{w}: {label}: connects a {ks} connector to a {ke} connector; one must be "
                                      f"an output and the other an input")
        if ks in sinks or ke in sources:        # SSP start/end do not imply a direction: data flows out -> in
            se, sc, ee, ec = ee, ec, se, sc
        ann = _read_annotation(c, "Connection", {"extrapolation", "coupling", "derivative", "average", "gain",
                                                 "offset", "negate", "convert_units"}, f"{w}: {label}")
        opts: dict[str, Any] = {}
        if ann is not None and ({"gain", "offset", "negate"} & set(ann.attrib)):
            linear = {}   # ours: the annotation says exactly what the LinearTransformation summarises
        opts.update(linear)
        if ann is not None:
            for key in ("gain", "offset"):
                if key in ann.attrib:
                    opts[key] = _parse_float(ann.get(key), f"{w}: {label}: {key}")
            for key in ("negate", "convert_units"):
                if key in ann.attrib:
                    opts[key] = _parse_bool(ann.get(key), f"{w}: {label}: {key}")
            if "extrapolation" in ann.attrib:
                opts["extrapolation"] = _parse_int(ann.get("extrapolation"), f"{w}: {label}: extrapolation")
            for key in ("coupling", "derivative", "average"):
                if key in ann.attrib:
                    opts[key] = ann.get(key)
        conns.append(Connection(se, sc, ee, ec, **opts))

    # experiment and master settings
    de = root.find("ssd:DefaultExperiment", NSMAP)
    start_time = 0.0
    file_stop = None
    if de is not None:
        if "startTime" in de.attrib:
            start_time = _parse_float(de.get("startTime"), f"{w}: DefaultExperiment startTime")
        if "stopTime" in de.attrib:
            file_stop = _parse_float(de.get("stopTime"), f"{w}: DefaultExperiment stopTime")
    ann = _read_annotation(sys_el, "System", {"step", "algorithm", "extrapolation", "coupling", "early_return"},
                           f"{w}: system {name!r}")
    settings: dict[str, Any] = {}
    file_step = None
    if ann is not None:
        aw = f"{w}: {ANNOTATION_TYPE} annotation"
        file_step = _float_attr(ann, "step", aw)
        if "algorithm" in ann.attrib:
            settings["algorithm"] = ann.get("algorithm")
        if "coupling" in ann.attrib:
            settings["coupling"] = ann.get("coupling")
        if "extrapolation" in ann.attrib:
            settings["extrapolation"] = _parse_int(ann.get("extrapolation"), f"{aw}: extrapolation")
        if "early_return" in ann.attrib:
            v = ann.get("early_return")
            if v not in ("true", "false"):
                raise SystemFileError(f"{aw}: early_return must be 'true' or 'false', got {v!r}")
            settings["early_return"] = v == "true"
        for child in _children(ann):
            tag = child.tag
            if tag == _q(EECOSIM_NS, "Order"):
                settings["order"] = [_required(e, "name", aw) for e in child.findall("ec:Element", NSMAP)]
            elif tag == _q(EECOSIM_NS, "Adaptive"):
                settings["adaptive"] = Adaptive(
                    [_required(e, "signal", aw) for e in child.findall("ec:Watch", NSMAP)],
                    _parse_float(child.get("tolerance", "1e-6"), f"{aw}: Adaptive tolerance"),
                    _parse_float(child.get("min_step", "1e-6"), f"{aw}: Adaptive min_step"))
            elif tag == _q(EECOSIM_NS, "Record"):
                settings["record_interval"] = _float_attr(child, "interval", f"{aw}: Record")
                vs = child.find("ec:Variables", NSMAP)
                if vs is not None:
                    settings["record_variables"] = [_required(e, "name", aw)
                                                    for e in vs.findall("ec:Variable", NSMAP)]
            else:
                raise SystemFileError(f"{aw}: unknown element {tag} (allowed: ec:Order, ec:Adaptive, ec:Record)")
    step = step if step is not None else file_step
    if step is None:
        raise SystemFileError(f"{ctx.origin}: no communication step: the file has no {ANNOTATION_TYPE!r} "
                              f"annotation giving one (SSP 1.0 has no standard place for it); pass step=<seconds>")
    stop = stop_time if stop_time is not None else file_stop
    if stop is None:
        raise SystemFileError(f"{ctx.origin}: no stop time: ssd:DefaultExperiment has no stopTime; "
                              f"pass stop_time=<seconds>")
    system = System(name=name, components=comps, connections=conns, step=step, stop_time=stop,
                    start_time=start_time, source=str(ctx.origin), **settings)
    system.validate()
    return system


def _required(el: etree._Element, key: str, where: str) -> str:
    v = el.get(key)
    if not v:
        raise SystemFileError(f"{where}: element {_local(el)} needs a {key!r} attribute")
    return v


# ---------------------------------------------------------------------------------------------------------- export

def _model_variables(fmu: Path) -> dict[str, tuple[str, str]] | None:
    """{variable name: (type, causality)} from the FMU's modelDescription.xml; None if it cannot be read."""
    try:
        from fmpy import read_model_description

        md = read_model_description(str(fmu), validate=False)
    except Exception:  # noqa: BLE001 - any unreadable FMU: export without types, the harness reports it on load
        return None
    return {v.name: (v.type, v.causality) for v in md.modelVariables}


def _uri_for(fmu: Path, ssd_dir: Path, relative_ok: bool) -> str:
    """A source URI for ``fmu``: relative (posix, percent-encoded) when it lies below ``ssd_dir``, else absolute."""
    fmu = fmu.resolve()
    if relative_ok:
        try:
            return quote(fmu.relative_to(ssd_dir.resolve()).as_posix(), safe="/")
        except ValueError:
            pass
    if os.name == "nt":  # pragma: no cover
        return fmu.as_uri()
    return quote(fmu.as_posix(), safe="/")


def _resource_name(fmu: Path, taken: set[str]) -> str:
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", fmu.stem) or "component"
    name, n = f"{stem}.fmu", 1
    while name.casefold() in taken:
        n += 1
        name = f"{stem}_{n}.fmu"
    taken.add(name.casefold())
    return name


def _kind_of(var: str, usage: str, md: dict | None, what: str) -> tuple[str, str | None]:
    """(connector kind, ssc type) of ``var`` used as ``usage`` ('input', 'output' or 'parameter')."""
    if md is None:
        return usage, None
    if var not in md:
        err = SystemFileError if usage == "parameter" else ConnectionSpecError
        raise err(f"{what}: the FMU has no variable {var!r}")
    vtype, causality = md[var]
    kind = causality if causality in CONNECTOR_KINDS else usage
    if usage == "input" and kind not in ("input", "inout"):
        raise ConnectionSpecError(f"{what}: variable {var!r} has causality {causality!r}, it cannot receive a "
                                  f"connection")
    if usage == "output" and kind not in ("output", "calculatedParameter", "inout"):
        if causality in ("input", "parameter"):
            raise ConnectionSpecError(f"{what}: variable {var!r} has causality {causality!r}, it cannot be the "
                                      f"source of a connection")
        kind = "output"
    if usage == "parameter" and kind not in CONNECTOR_KINDS:
        kind = "parameter"
    return kind, _TYPE_TO_SSC.get(vtype)


def _parameter_xml(param: etree._Element, name: str, value: Any, md_type: str | None, what: str) -> None:
    if isinstance(value, bool):
        kind = "Boolean"
    elif isinstance(value, int):
        kind = "Integer"
    elif isinstance(value, float):
        kind = "Real"
    elif isinstance(value, str):
        kind = "String"
    else:
        raise SystemFileError(f"{what}: parameter {name!r} = {value!r}: only float, int, bool and str values can "
                              f"be written to SSP")
    # follow the FMU's declared type where the value converts without loss
    if md_type == "Real" and kind in ("Integer", "Boolean") and not isinstance(value, bool):
        kind = "Real"
    elif md_type == "Integer" and kind == "Real" and math.isfinite(value) and float(value).is_integer():
        kind = "Integer"
    if kind == "Boolean":
        _sub(param, SSV_NS, "Boolean", value="true" if value else "false")
    elif kind == "Integer":
        if not _INT32[0] <= int(value) <= _INT32[1]:
            raise SystemFileError(f"{what}: parameter {name!r} = {value!r} does not fit an SSP Integer (32 bit)")
        _sub(param, SSV_NS, "Integer", value=str(int(value)))
    elif kind == "Real":
        _sub(param, SSV_NS, "Real", value=_fmt_float(value))
    else:
        _sub(param, SSV_NS, "String", value=_text(value, f"{what}: parameter {name!r}"))


def system_to_ssd(system: System, sources: dict[str, str], fmu_files: dict[str, Path]) -> bytes:
    """The SSP 1.0 ``SystemStructure.ssd`` of ``system`` as UTF-8 bytes.

    ``sources`` gives each component's ``source`` URI, ``fmu_files`` its FMU file (read for connector kinds and
    types; a missing or unreadable FMU gives connectors without a type, with kinds from their use).
    """
    w = system._where()
    by_file: dict[str, dict | None] = {}
    mds: dict[str, dict | None] = {}
    for c in system.components:
        f = fmu_files[c.name]
        key = str(f.resolve()) if f.exists() else str(f)
        if key not in by_file:
            by_file[key] = _model_variables(f) if f.is_file() else None
        mds[c.name] = by_file[key]

    # connectors each component needs: connection endpoints, derivative/average outputs, bound parameters
    conn_of: dict[str, dict[str, tuple[str, str | None]]] = {c.name: {} for c in system.components}

    def need(comp: str, var: str, usage: str, what: str) -> None:
        system.component(comp)
        kind = _kind_of(var, usage, mds[comp], f"{w}{what}: component {comp!r}")
        if var not in conn_of[comp]:
            conn_of[comp][var] = kind

    for cn in system.connections:
        what = f"connection {cn}"
        need(cn.src, cn.src_var, "output", what)
        need(cn.dst, cn.dst_var, "input", what)
        if cn.derivative:
            comp, dot, var = cn.derivative.partition(".")
            if not dot:
                raise ConnectionSpecError(f"{w}{what}: derivative {cn.derivative!r} must read 'component.variable'")
            need(comp, var, "output", f"{what} (derivative)")
        if cn.average:
            need(cn.src, cn.average, "output", f"{what} (average)")
        elif (cn.coupling or system.coupling) == "averaged":
            md = mds[cn.src]
            if md is not None and f"{cn.src_var}_avg" in md:
                need(cn.src, f"{cn.src_var}_avg", "output", f"{what} (average)")
    for c in system.components:
        for pname in c.parameters:
            need(c.name, pname, "parameter", f"component {c.name!r}")

    root = etree.Element(_q(SSD_NS, "SystemStructureDescription"), nsmap=NSMAP)
    root.set("version", "1.0")
    root.set("name", _text(system.name, "system name"))
    root.set("generationTool", "eecosim")
    sys_el = _sub(root, SSD_NS, "System", name=system.name)
    elements = _sub(sys_el, SSD_NS, "Elements")
    for c in system.components:
        md = mds[c.name]
        el = _sub(elements, SSD_NS, "Component", name=c.name, type=FMU_MIME, source=sources[c.name])
        if md is not None:
            el.set("implementation", "CoSimulation")
        if conn_of[c.name]:
            cs = _sub(el, SSD_NS, "Connectors")
            for var, (kind, ssc_type) in conn_of[c.name].items():
                con = _sub(cs, SSD_NS, "Connector", name=var, kind=kind)
                if ssc_type:
                    _sub(con, SSC_NS, ssc_type)
        if c.parameters:
            pb = _sub(_sub(el, SSD_NS, "ParameterBindings"), SSD_NS, "ParameterBinding")
            # one name for every component's set: hosts that apply parameter sets by name (Ecos:
            # --parameterSet initialValues) then apply them all
            ps = _sub(_sub(pb, SSD_NS, "ParameterValues"), SSV_NS, "ParameterSet", version="1.0",
                      name=PARAMETER_SET)
            params = _sub(ps, SSV_NS, "Parameters")
            for pname, value in c.parameters.items():
                md_type = _TYPE_TO_SSC.get(md[pname][0]) if md and pname in md else None
                _parameter_xml(_sub(params, SSV_NS, "Parameter", name=pname), pname, value, md_type,
                               f"{w}component {c.name!r}")
        if c.step is not None or c.signals:
            ca = _annotation(el, "Component")
            if c.step is not None:
                ca.set("step", _fmt_float(c.step))
            if c.signals:
                ca.set("signals", ";".join(f"{k}={v}" for k, v in c.signals.items()))
    if system.connections:
        conns = _sub(sys_el, SSD_NS, "Connections")
        for cn in system.connections:
            ce = _sub(conns, SSD_NS, "Connection", startElement=cn.src, startConnector=cn.src_var,
                      endElement=cn.dst, endConnector=cn.dst_var)
            opts = {k: getattr(cn, k) for k in Connection.OPTIONS if getattr(cn, k) is not None}
            if cn.gain is not None or cn.offset is not None or cn.negate:
                # for other tools; ours reads the exact options from the annotation
                factor = (-1.0 if cn.negate else 1.0) * (1.0 if cn.gain is None else cn.gain)
                _sub(ce, SSC_NS, "LinearTransformation", factor=_fmt_float(factor),
                     offset=_fmt_float(0.0 if cn.offset is None else cn.offset))
            if opts:
                a = _annotation(ce, "Connection")
                for k, v in opts.items():
                    if isinstance(v, bool):
                        a.set(k, "true" if v else "false")
                    elif isinstance(v, float):
                        a.set(k, _fmt_float(v))
                    else:
                        a.set(k, _text(v, f"{w}connection {cn}: {k}"))
    a = _annotation(sys_el, "System")
    a.set("step", _fmt_float(system.step))
    a.set("algorithm", _text(system.algorithm, "algorithm"))
    a.set("extrapolation", str(int(system.extrapolation)))
    a.set("coupling", _text(system.coupling, "coupling"))
    if system.early_return is not True:
        a.set("early_return", "false")
    if system.order is not None:
        order = _sub(a, EECOSIM_NS, "Order")
        for n in system.order:
            _sub(order, EECOSIM_NS, "Element", name=n)
    if system.adaptive is not None:
        ad = _sub(a, EECOSIM_NS, "Adaptive", tolerance=_fmt_float(system.adaptive.tolerance),
                  min_step=_fmt_float(system.adaptive.min_step))
        for s in system.adaptive.watch:
            _sub(ad, EECOSIM_NS, "Watch", signal=s)
    if system.record_variables is not None or system.record_interval is not None:
        rec = _sub(a, EECOSIM_NS, "Record")
        if system.record_interval is not None:
            rec.set("interval", _fmt_float(system.record_interval))
        if system.record_variables is not None:
            vs = _sub(rec, EECOSIM_NS, "Variables")
            for v in system.record_variables:
                _sub(vs, EECOSIM_NS, "Variable", name=v)
    _sub(root, SSD_NS, "DefaultExperiment", startTime=_fmt_float(system.start_time),
         stopTime=_fmt_float(system.stop_time))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


_SCHEMAS: dict[str, etree.XMLSchema] = {}


def _schema(name: str) -> etree.XMLSchema:
    if name not in _SCHEMAS:
        import fmpy.ssp

        _SCHEMAS[name] = etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / name))
    return _SCHEMAS[name]


def validate_ssd(xml: bytes, where: str = "SystemStructure.ssd") -> None:
    """Check SSD bytes against the SSP 1.0 XML schemas shipped with fmpy (the SSD schema, and the SSV schema for
    every inline ``ssv:ParameterSet``, which the SSD schema leaves unchecked); SystemFileError listing the
    schema errors otherwise."""
    root = _parse_xml(xml, where)
    checks = [(root, "SystemStructureDescription.xsd")]
    checks += [(ps, "SystemStructureParameterValues.xsd") for ps in root.iter(_q(SSV_NS, "ParameterSet"))]
    for el, xsd in checks:
        schema = _schema(xsd)
        if not schema.validate(etree.ElementTree(etree.fromstring(etree.tostring(el)))):
            errors = "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)
            raise SystemFileError(f"{where}: does not validate against {xsd}: {errors}")


def save_ssp(system: System, path: str | Path, embed_fmus: bool = True, *, validate: bool = True) -> Path:
    """Write ``system`` as an SSP 1.0 archive (``.ssp``) or a bare ``SystemStructure``-style ``.ssd``; returns path.

    ``.ssp``: a zip with ``SystemStructure.ssd`` and, with ``embed_fmus``, a copy of each component's FMU (resolved
    with :meth:`System.fmu_path`) as ``resources/<name>.fmu`` - components using the same FMU file share one
    resource; without ``embed_fmus`` the SSD names the FMUs by absolute path. ``.ssd``: just the XML, FMUs
    referenced relative to the ``.ssd`` when below its folder, else by absolute path (``embed_fmus`` does not
    apply). Connectors are declared for every connected variable and bound parameter, kinds and types taken from
    the FMU's modelDescription.xml. Step sizes, algorithm and coupling options go into the ``org.eecosim.cosim``
    annotations (see the module documentation). With ``validate`` the SSD is checked against the SSP 1.0 schemas
    (:func:`validate_ssd`) before anything is written. The file is replaced atomically.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".ssp", ".ssd"):
        raise SystemFileError(f"{path}: SSP export needs a .ssp or .ssd file name")
    system.validate()
    fmu_files = {c.name: Path(system.fmu_path(c)) for c in system.components}
    sources: dict[str, str] = {}
    resources: dict[str, tuple[str, Path]] = {}   # resolved FMU path -> (arc name, file)
    if suffix == ".ssp" and embed_fmus:
        taken: set[str] = set()
        for c in system.components:
            f = fmu_files[c.name]
            if not f.is_file():
                raise SystemFileError(f"{system._where()}component {c.name!r}: FMU {f} does not exist; cannot embed "
                                      f"it in {path}")
            key = str(f.resolve())
            if key not in resources:
                resources[key] = (f"resources/{_resource_name(f, taken)}", f)
            sources[c.name] = resources[key][0]
    else:
        for c in system.components:
            sources[c.name] = _uri_for(fmu_files[c.name], path.parent, relative_ok=suffix == ".ssd")
    xml = system_to_ssd(system, sources, fmu_files)
    if validate:
        validate_ssd(xml, f"{path} ({SSD_ENTRY})" if suffix == ".ssp" else str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            if suffix == ".ssd":
                f.write(xml)
            else:
                with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
                    zf.writestr(SSD_ENTRY, xml)
                    for arcname, file in resources.values():
                        zf.write(file, arcname)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path

