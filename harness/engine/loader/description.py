"""``modelDescription.xml``: the hardened parser, schema and semantic checks, :func:`read_description`."""

from __future__ import annotations

import copy
import io
import re
import threading
import zipfile
from pathlib import Path
from typing import Any

from eecosim.engine.errors import FmuLoadError, FmuValidationError, UnsupportedFmu
import eecosim.engine.loader.archive as archive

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
    import fmpy
    from lxml import etree

    with _SCHEMA_LOCK:
        if major not in _SCHEMAS:
            f = Path(fmpy.__file__).parent / "schema" / f"fmi{major}" / f"fmi{major}ModelDescription.xsd"
            _SCHEMAS[major] = etree.XMLSchema(etree.parse(str(f)))
        return _SCHEMAS[major]


_BASE2 = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}


def _variable_elements(root, fmi3: bool) -> list:
    mv = root.find("ModelVariables")
    if mv is None:
        return []
    if fmi3:
        return [el for el in mv if isinstance(el.tag, str)]
    return [el for el in mv if el.tag == "ScalarVariable"]


def _variable_lines(variables: list) -> dict:
    """line -> the name of the variable whose element (or a child of it) starts at that line (the first one
    there). Built once for all the schema errors: one pass over the variables' elements."""
    owner = {}
    for v in variables:
        name = v.get("name")
        for el in v.iter():
            owner.setdefault(el.sourceline, name)
    return owner


_LIST_SLICE = 256     # elements of a long list validated at a time (see _schema_errors)


def _schema_errors(schema, root) -> list[tuple[int, int, str]]:
    """(line, column, message) of every violation of ``schema`` in ``root``, in document order; linear in the size
    of the document.

    libxml2 names the node of each violation by its XPath, which counts the node's siblings: a violation late in a
    list of n elements costs O(n), so n invalid variables cost O(n^2) (20,000: half a minute; 2,000 copies of a
    variable without its name: 6 s). A list of more than _LIST_SLICE elements below the root (ModelVariables,
    ModelStructure/Outputs, ...) is therefore validated a slice at a time: the whole document once with each such
    list cut to its first element (the violations outside the lists), then each slice of a list, after the element
    before it (for the order of a sequence), inside a copy of the list's ancestors whose other children are left
    empty (the violations inside the slice). Sound for the FMI schemas: no identity constraints, and below the
    root every content model that admits that many children repeats elements whose first is required at most, so
    the elements of a slice are valid there exactly where they are valid in the whole list. (A parent's content
    is not checked past its first out-of-place child, so an invalid list can show more violations sliced than
    whole: each a real one.)"""
    if not _long_lists(root):
        schema.validate(root)
        return [(e.line, e.column, e.message) for e in schema.error_log]
    work = copy.deepcopy(root)
    found = _slice_errors(schema, work, _long_lists(work))
    found.sort(key=lambda e: e[0])          # stable: document order within a line
    return [(line, column, message) for line, column, message, _ in found]


def _elements(el) -> list:
    return [c for c in el if isinstance(c.tag, str)]


def _long_lists(root) -> list:
    """The elements below ``root`` (not ``root`` itself, whose content is a fixed sequence) with more than
    _LIST_SLICE element children, none inside another, in document order."""
    out, stack = [], _elements(root)[::-1]
    while stack:
        el = stack.pop()
        children = _elements(el)
        if len(children) > _LIST_SLICE:
            out.append(el)
        else:
            stack.extend(children[::-1])
    return out


def _under(path: str, prefixes: set) -> bool:
    """Whether the node at XPath ``path`` is strictly inside an element whose path is in ``prefixes``."""
    i = path.find("/", 1)
    while i != -1:
        if path[:i] in prefixes:
            return True
        i = path.find("/", i + 1)
    return False


def _shell(el):
    """(root, empty copy of ``el``) of a new document of ``el``'s ancestors with their attributes, the other
    children of each as empty elements of the same tags."""
    from lxml import etree

    chain = list(el.iterancestors())[::-1] + [el]
    top = etree.Element(chain[0].tag, dict(chain[0].attrib), nsmap=chain[0].nsmap)
    cur = top
    for parent, node in zip(chain, chain[1:]):
        below = None
        for sib in _elements(parent):
            if sib is node:
                below = etree.SubElement(cur, node.tag, dict(node.attrib), nsmap=node.nsmap)
            else:
                etree.SubElement(cur, sib.tag)
        cur = below
    return top, cur


def _log(schema, root) -> list[tuple[int, int, str, str]]:
    schema.validate(root)
    return [(e.line, e.column, e.message, e.path or "") for e in schema.error_log]


def _slice_errors(schema, root, lists) -> list[tuple[int, int, str, str]]:
    """(line, column, message, XPath) of the violations in ``root`` (changed here), whose outermost long lists are
    ``lists`` (see :func:`_schema_errors`)."""
    tree = root.getroottree()
    paths = {tree.getpath(L) for L in lists}
    items = [_elements(L) for L in lists]
    for L, its in zip(lists, items):
        L[:] = its[:1]
    found = [e for e in _log(schema, root) if not _under(e[3], paths)]
    for L, its in zip(lists, items):
        for start in range(0, len(its), _LIST_SLICE):
            top, S = _shell(L)
            before = [copy.deepcopy(its[start - 1])] if start else []
            S.extend(before + [copy.deepcopy(x) for x in its[start:start + _LIST_SLICE]])
            shell = top.getroottree()
            inside = {shell.getpath(S)}
            skip = {shell.getpath(before[0])} if before else set()
            nested = _long_lists(top)
            errors = _slice_errors(schema, top, nested) if nested else _log(schema, top)
            found += [e for e in errors if _under(e[3], inside) and not (e[3] in skip or _under(e[3], skip))]
    return found


def _xml_problems(root, fmi3: bool) -> list[str]:
    """Schema violations and duplicate names and value references, each with line and variable name; linear in
    the number of elements and problems."""
    problems = []
    variables = _variable_elements(root, fmi3)
    schema = _schema("3" if fmi3 else "2")
    errors = _schema_errors(schema, root)
    if errors:
        owner = _variable_lines(variables)
        for line, column, message in errors:
            name = owner.get(line)
            var = f" (variable {name!r})" if name else ""
            problems.append(f"line {line}, column {column}{var}: {message}")
    names: dict[str, int] = {}
    vrs: dict[tuple, Any] = {}
    for v in variables:
        name, line = v.get("name"), v.sourceline
        if name is None:
            pass                                   # the schema reports it (not a duplicate of the others)
        elif name in names:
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


def scheduled_only(path, md) -> UnsupportedFmu | None:
    """The refusal of an FMU that offers only FMI 3.0 Scheduled Execution (no co-simulation, no Model Exchange),
    or None."""
    if md.coSimulation is None and md.modelExchange is None and getattr(md, "scheduledExecution", None) is not None:
        return UnsupportedFmu(f"{path}: offers only Scheduled Execution (FMI 3.0 ScheduledExecution, no CoSimulation "
                              f"or ModelExchange element), which eecosim cannot run: it runs co-simulation FMUs "
                              f"(FMI 2.0 and 3.0) and FMI 2.0 Model Exchange FMUs")
    return None


def _unsigned_bounds(root, md) -> None:
    """The min/max of FMI 3.0 UInt variables, which fmpy 0.3 does not read (it reads them only for types named
    Float*/Int*/Enumeration), from the XML."""
    elements = {el.get("name"): el for el in _variable_elements(root, True)}
    for v in md.modelVariables:
        if str(v.type).startswith("UInt"):
            el = elements.get(v.name)
            if el is not None:
                v.min = el.get("min") if v.min is None else v.min
                v.max = el.get("max") if v.max is None else v.max


def _fmpy_read(xml: bytes):
    """fmpy's ModelDescription of exactly these (checked) bytes."""
    from fmpy import read_model_description

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr(archive.MODEL_DESCRIPTION, xml)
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
        f = path / archive.MODEL_DESCRIPTION
        if not f.is_file():
            raise FmuValidationError(f"{path} does not contain {archive.MODEL_DESCRIPTION}")
        return f.read_bytes(), None
    if path.is_file() and path.suffix.lower() == ".xml":
        return path.read_bytes(), None
    infos = archive.check_archive(path)
    with zipfile.ZipFile(path) as zf:
        return archive._read_member(zf, zf.getinfo(archive.MODEL_DESCRIPTION), path, FmuLoadError), infos


def read_description(path: str | Path):
    """The FMU's model description (fmpy's ModelDescription) after the archive checks and the XML checks of the
    module docstring; FmuLoadError or its subclasses naming the file otherwise.

    ``path``: an .fmu, an extracted FMU folder or a modelDescription.xml. The returned object also has
    ``fmi_major`` (2 or 3: the ``fmiVersion`` parsed once), ``source`` (``path``), ``bundle`` (the ``eecosim_<Name>_<hash>`` package our build bundles, or None),
    ``bundle_hash`` (its source hash prefix, or None), ``pythonfmu`` (PythonFMU version, or None) and ``warnings``
    (what fmpy's semantic checks found: start values, causality x variability x initial, units).
    """
    path = Path(path)
    xml, infos = _xml_bytes(path)
    return _describe(path, xml, infos)


def fmi_major_of(version: str | None) -> int | None:
    """The FMI major version of a ``fmiVersion`` attribute: 2 for "2.0", 3 for "3.x", None for anything else
    (unsupported). Parsed once, where the description is read (``Description.fmi_major``); every other module
    compares that integer, never the string."""
    if version == "2.0":
        return 2
    if version is not None and version.startswith("3."):
        return 3
    return None


def _describe(path: Path, xml: bytes, infos):
    where = f"{path} ({archive.MODEL_DESCRIPTION})" if path.suffix.lower() != ".xml" else str(path)
    root = parse_xml(xml, where)
    if root.tag != "fmiModelDescription":
        raise FmuValidationError(f"{where}: the root element is <{root.tag}>, not <fmiModelDescription>")
    version = root.get("fmiVersion")
    major = fmi_major_of(version)
    if major is None:
        missing = " (the attribute is missing)" if version is None else ""
        raise UnsupportedFmu(f"{path}: fmiVersion={version}{missing}; only FMI 2.0 and 3.0 are supported")
    fmi3 = major == 3
    problems = _xml_problems(root, fmi3)
    md = None
    try:
        md = _fmpy_read(xml)
    except Exception as exc:
        if not problems:
            raise FmuValidationError(f"{where} is invalid", [f"{type(exc).__name__}: {exc}"]) from None
    if md is not None and fmi3:
        _unsigned_bounds(root, md)
    warnings = _semantic_problems(md) if md is not None else []
    if problems:
        raise FmuValidationError(f"{where} is invalid ({len(problems)} problem{'s' * (len(problems) > 1)})",
                                 problems)
    names = [i.filename for i in infos] if infos is not None else _folder_names(path)
    bundle, bundle_hash = _bundle(names)
    return _description_class()(**{a.name: getattr(md, a.name) for a in _attrs_fields(md)}, fmi_major=major,
                                source=str(path), bundle=bundle, bundle_hash=bundle_hash,
                                pythonfmu=_pythonfmu_version(path, names, root), warnings=warnings)


_DESCRIPTION_CLASS = None


def _attrs_fields(md):
    import attrs

    return [a for a in attrs.fields(type(md)) if a.init]


def _description_class():
    """fmpy's ModelDescription (a slotted attrs class) with our fields: ``fmi_major``, ``source``, ``bundle``,
    ``bundle_hash``, ``pythonfmu`` and ``warnings``."""
    global _DESCRIPTION_CLASS
    if _DESCRIPTION_CLASS is None:
        import attrs
        from fmpy.model_description import ModelDescription

        @attrs.define(eq=False)
        class Description(ModelDescription):
            fmi_major: int = attrs.field(default=2, repr=False)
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
