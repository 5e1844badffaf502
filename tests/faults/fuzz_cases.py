"""Generated and mutated inputs for the loaders (issue 17 item 1), shared by tests/faults/test_fuzz.py (a few
hundred cases) and benchmarks/fuzz.py (10,000 per kind).

Every input kind has a hypothesis strategy of *cases* (a seed input plus a list of mutations, or a generated
structure) and a ``run_<kind>(case, seeds, work)`` that writes the case under ``work`` and feeds it to the
loader. The promise checked: the loader returns, or raises one of our error types
(:class:`eecosim.engine.errors.CosimError`, which the studies' SweepError is) with a message naming the file;
never another exception, a hang (:data:`TIMEOUT` s of CPU time, or :data:`BLOCKED` s of wall time in which it
does not even use that: load on the machine does not make a case a hang) or a leftover temporary folder. A broken
promise raises :class:`Broken`.

Kinds: ``xml`` (modelDescription.xml to :func:`read_description`, as a folder, a bare .xml or inside a zip),
``archive`` (FMU archives to ``check_archive``/``read_description``/``preflight_fmu``/``extract_fmu``),
``grid`` (``--grid`` items to :func:`parse_grid`; no file to name), ``toml`` (system tables to :func:`system_from_dict`), ``toml_text`` (system file text to :func:`load_toml`),
``events`` (scenario event tables to :func:`system_from_dict`, then the scenario player), ``ssp`` (SSD files
and SSP archives to :func:`load_ssp`) and ``points`` (``--points`` CSVs to :func:`points_from_csv`).
"""

from __future__ import annotations

import copy
import io
import os
import re
import shutil
import signal
import tempfile
import traceback
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT = 20          # seconds of CPU time one case may take before it counts as a hang (its work, not the load)
BLOCKED = 120         # seconds of wall time a case that does not use its CPU time may wait (blocked) before that


class Broken(AssertionError):
    """A case broke the promise: a foreign exception, a message not naming the file, a hang or a leftover.
    ``key`` identifies the failure (exception type and where in our code it passed) to count it once."""

    key = None


class _Hang(BaseException):
    pass


@contextmanager
def _deadline(cpu_seconds: float, wall_seconds: float = BLOCKED):
    """Raise _Hang in the block after ``cpu_seconds`` of this process's CPU time (ITIMER_PROF: user + system,
    whatever else runs on the machine) or, blocked, after ``wall_seconds`` of wall time."""
    if cpu_seconds <= 0 or not hasattr(signal, "SIGPROF"):
        yield
        return

    def fire(signum, frame):
        raise _Hang("cpu" if signum == signal.SIGPROF else "wall")

    old = signal.signal(signal.SIGPROF, fire), signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_PROF, cpu_seconds)
    signal.setitimer(signal.ITIMER_REAL, wall_seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGPROF, old[0])
        signal.signal(signal.SIGALRM, old[1])


def expect(call, names: list[str], what: str, timeout: float = TIMEOUT):
    """Call ``call()``; it may return (its value is returned) or raise a CosimError whose message contains one
    of ``names``. Anything else, or ``timeout`` s of CPU time (:func:`_deadline`), raises Broken describing
    ``what``."""
    from eecosim.engine.errors import CosimError

    try:
        with _deadline(timeout):
            return call()
    except _Hang as exc:
        if exc.args and exc.args[0] == "wall":
            raise Broken(f"{what}: no answer within {BLOCKED} s of wall time, without using {timeout} s of CPU "
                         f"time (blocked: a hang)") from None
        raise Broken(f"{what}: no answer within {timeout} s of CPU time (hang)") from None
    except CosimError as exc:
        msg = str(exc)
        if names and not any(n in msg for n in names):
            raise Broken(f"{what}: {type(exc).__name__} does not name the file ({names[0]}): {msg[:300]}") from None
        return exc
    except Exception as exc:
        where = traceback.extract_tb(exc.__traceback__)
        ours = [f for f in where if "/harness/" in f.filename] or where
        broken = Broken(f"{what}: {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}")
        broken.key = f"{type(exc).__name__} at {Path(ours[-1].filename).name}:{ours[-1].lineno}"
        raise broken from None


# ---------------------------------------------------------------------------------------------- the seeds

@dataclass
class Seeds:
    """Real inputs the mutations start from."""

    fmus: list[Path]               # FMU archives (small ones first)
    xmls: list[bytes]              # their modelDescription.xml
    system_toml: str               # harness/systems/fig5.toml
    system: dict                   # ... parsed
    ssd: bytes                     # an SSD of a two-component system naming ``fmus`` by absolute path
    ssp_fmus: dict                 # component -> FMU path used in ``ssd``


def make_seeds(fmus: list[Path], work: Path) -> Seeds:
    """The seeds from built FMUs (e.g. tests/faults/slaves/counter.py and the native FMUs)."""
    import tomllib

    from eecosim.engine.formats.ssp import save_ssp
    from eecosim.engine.system import Component, Connection, System

    fmus = [Path(f) for f in fmus]
    xmls = []
    for f in fmus:
        with zipfile.ZipFile(f) as zf:
            xmls.append(zf.read("modelDescription.xml"))
    text = (ROOT / "harness" / "systems" / "fig5.toml").read_text()
    robot = next((f for f in fmus if "Robot" in f.name), fmus[0])
    ee = next((f for f in fmus if "EndEffector" in f.name), fmus[0])
    system = System(name="fuzz", components=[Component("robot", str(robot)), Component("ee", str(ee))],
                    connections=[], step=1e-3, stop_time=0.01)
    if robot != ee and "Robot" in robot.name:
        system.connections = [Connection("robot", "x_r", "ee", "x_r"), Connection("ee", "F_robot", "robot", "F_robot")]
        system.components[0].parameters = {"V_c": 0.05}
    work.mkdir(parents=True, exist_ok=True)
    ssd = save_ssp(system, work / "seed.ssd").read_bytes()
    return Seeds(fmus, xmls, text, tomllib.loads(text), ssd, {"robot": robot, "ee": ee})


# ------------------------------------------------------------------------------------ values and strings

WEIRD_VALUES = ["", " ", "-1", "0", "-0", "1e400", "-1e400", "nan", "NaN", "inf", "-inf", "1e-400",
                "99999999999999999999999999999999", "-2147483649", "4294967296", "18446744073709551616",
                "0x10", "1_000", "true", "false", "abc", "1.5.2", "..", "/", "..\\..", "${x}", "&amp;", "é",
                "\u202e", "\U0001f600", "x" * 5000, "9" * 5000, "1e99999", "input", "output", "parameter",
                "fixed", "tunable", "continuous", "discrete", "exact", "calculated", "approx", "2.0", "3.0",
                "1.0", "3.0-beta", "local", "independent", "0.0.0"]

ODD_NAMES = ["../x", "/abs", "C:/x", "C:x", "a\\b", "", "/", ".", "./modelDescription.xml", "binaries/linux64/../../../x",
             "MODELDESCRIPTION.XML", "modelDescription.xml/", "dir/", "ü/ß.txt", "a" * 300, "x\x01y",
             "resources//a", "binaries/linux64/", "binaries", "documentation/../modelDescription.xml", "\u202e.so",
             "sources/x.c", "resources/slavemodule.txt", "//server/share", "a/./b", "con", "aux.txt"]

TAGS = ["ScalarVariable", "Real", "Integer", "Boolean", "String", "Enumeration", "CoSimulation", "ModelExchange",
        "ModelVariables", "ModelStructure", "Outputs", "Unknown", "UnitDefinitions", "Unit", "BaseUnit",
        "TypeDefinitions", "SimpleType", "DefaultExperiment", "Float64", "Int32", "fmiModelDescription",
        "LogCategories", "Category", "Annotations", "VendorAnnotations", "Tool", "foo", "x:y", "Item",
        "InitialUnknowns", "Derivatives", "SourceFiles", "File"]

ATTRS = ["name", "valueReference", "causality", "variability", "initial", "start", "min", "max", "nominal",
         "declaredType", "unit", "fmiVersion", "modelName", "guid", "instantiationToken", "modelIdentifier",
         "numberOfEventIndicators", "canGetAndSetFMUstate", "index", "dependencies", "derivative", "reinit",
         "startTime", "stopTime", "stepSize", "tolerance", "description", "foo", "xmlns:x", "value"]

ENCODINGS = ["utf-16", "utf-16-le", "utf-16-be", "utf-32", "latin-1", "cp500", "utf-8-sig", "decl-latin-1",
             "decl-bogus", "decl-utf-16", "invalid-utf8", "nul-bytes", "decl-ebcdic"]

weird_value = st.one_of(st.sampled_from(WEIRD_VALUES), st.text(max_size=30),
                        st.integers(-2 ** 70, 2 ** 70).map(str),
                        st.floats(allow_nan=True, allow_infinity=True).map(repr))


def _encode(data: bytes, how: str) -> bytes:
    text = data.decode("utf-8", "replace")
    body = re.sub(r"^<\?xml[^>]*\?>\s*", "", text)
    if how in ("utf-16", "utf-16-le", "utf-16-be", "utf-32", "latin-1", "cp500", "utf-8-sig"):
        decl = f'<?xml version="1.0" encoding="{how.upper()}"?>\n'
        return (decl + body).encode(how, "replace")
    if how == "decl-latin-1":               # declared latin-1, bytes utf-8 (with a non-ASCII name)
        return ('<?xml version="1.0" encoding="ISO-8859-1"?>\n' + body.replace('name="', 'name="é', 1)).encode()
    if how == "decl-bogus":
        return ('<?xml version="1.0" encoding="x-no-such-codec"?>\n' + body).encode()
    if how == "decl-utf-16":               # says UTF-16, is UTF-8
        return ('<?xml version="1.0" encoding="UTF-16"?>\n' + body).encode()
    if how == "decl-ebcdic":
        return ('<?xml version="1.0" encoding="EBCDIC-US"?>\n' + body).encode()
    if how == "invalid-utf8":
        return data.replace(b'name="', b'name="\xff\xfe\xc3', 1)
    if how == "nul-bytes":
        return data.replace(b">", b">\x00", 3)
    return data


# -------------------------------------------------------------------------------- XML mutations (lxml tree)

xml_mutation = st.one_of(
    st.tuples(st.just("del_attr"), st.integers(0, 10 ** 6), st.integers(0, 50)),
    st.tuples(st.just("set_attr"), st.integers(0, 10 ** 6), st.sampled_from(ATTRS), weird_value),
    st.tuples(st.just("dup_attr"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("del_elem"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("dup_elem"), st.integers(0, 10 ** 6), st.integers(1, 3)),
    st.tuples(st.just("add_elem"), st.integers(0, 10 ** 6), st.sampled_from(TAGS),
              st.dictionaries(st.sampled_from(ATTRS[:12]), st.sampled_from(WEIRD_VALUES[:20]), max_size=3)),
    st.tuples(st.just("move_elem"), st.integers(0, 10 ** 6), st.integers(0, 10 ** 6)),
    st.tuples(st.just("nest"), st.integers(0, 10 ** 6), st.sampled_from([3, 50, 255, 300, 3000, 50000])),
    st.tuples(st.just("text"), st.integers(0, 10 ** 6), weird_value),
    st.tuples(st.just("many_vars"), st.sampled_from([10, 200, 2000])),
    st.tuples(st.just("encoding"), st.sampled_from(ENCODINGS)),
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(0, 255)),
    st.tuples(st.just("insert"), st.floats(0, 1), st.sampled_from(
        [b"<", b">", b"&", b"&bogus;", b"]]>", b"<!--", b"<?pi x?>", b"<![CDATA[x]]>", b"\"", b"'", b"\x00",
         b"<!DOCTYPE x>", b"\xef\xbb\xbf", b"&#0;", b"&#xD800;", b"<x:y/>", b"</fmiModelDescription>"])),
)

xml_case = st.tuples(st.integers(0, 10 ** 6), st.lists(xml_mutation, min_size=1, max_size=4),
                     st.sampled_from(["folder", "xml", "zip"]))


def mutate_xml(data: bytes, mutations) -> bytes:
    """``data`` (a well-formed XML document) after the mutations, in order; tree mutations on a parse of it, byte
    mutations on its bytes (after which further tree mutations are skipped)."""
    from lxml import etree

    tree = None
    for m in mutations:
        kind = m[0]
        if kind in ("truncate", "flip", "insert", "encoding", "dup_attr", "nest"):
            if tree is not None:
                data, tree = etree.tostring(tree, xml_declaration=True, encoding="UTF-8"), None
            if kind == "truncate":
                data = data[:int(m[1] * len(data))]
            elif kind == "flip" and data:
                i = min(int(m[1] * len(data)), len(data) - 1)
                data = data[:i] + bytes([data[i] ^ (m[2] or 1)]) + data[i + 1:]
            elif kind == "insert":
                i = int(m[1] * len(data))
                data = data[:i] + m[2] + data[i:]
            elif kind == "encoding":
                data = _encode(data, m[1])
            elif kind == "dup_attr":
                found = list(re.finditer(rb'\s([\w:]+)="[^"]*"', data))
                if found:
                    a = found[m[1] % len(found)]
                    data = data[:a.end()] + a.group(0) + data[a.end():]
            elif kind == "nest":
                tags = [t for t in re.finditer(rb"<([A-Za-z]\w*)[^>]*?(?<!/)>", data)]
                if tags:
                    t = tags[m[1] % len(tags)]
                    depth = m[2]
                    data = data[:t.end()] + b"<a>" * depth + b"</a>" * depth + data[t.end():]
            continue
        if tree is None:
            try:
                tree = etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True, recover=False))
            except (etree.XMLSyntaxError, ValueError):
                continue           # an earlier byte mutation broke it; later tree mutations do not apply
        els = [e for e in tree.iter() if isinstance(e.tag, str)]
        el = els[m[1] % len(els)] if kind not in ("many_vars",) else None
        try:
            if kind == "del_attr" and el.attrib:
                keys = list(el.attrib)
                del el.attrib[keys[m[2] % len(keys)]]
            elif kind == "set_attr":
                if m[2] == "xmlns:x":
                    continue
                el.set(m[2], m[3])
            elif kind == "del_elem" and el.getparent() is not None:
                el.getparent().remove(el)
            elif kind == "dup_elem" and el.getparent() is not None:
                for _ in range(m[2]):
                    el.addnext(copy.deepcopy(el))
            elif kind == "add_elem":
                child = etree.SubElement(el, m[2].replace("x:", "")) if ":" in m[2] else etree.SubElement(el, m[2])
                for k, v in m[3].items():
                    child.set(k, v)
            elif kind == "move_elem":
                other = els[m[2] % len(els)]
                if el.getparent() is not None and other is not el and el not in other.iterancestors():
                    other.append(el)
            elif kind == "text":
                el.text = m[2]
            elif kind == "many_vars":
                mv = tree.find("ModelVariables")
                if mv is not None and len(mv):
                    for _ in range(m[1]):
                        mv.append(copy.deepcopy(mv[-1]))
        except (ValueError, TypeError):
            continue               # lxml refuses the value (control characters, bad names): not a case
    if tree is not None:
        data = etree.tostring(tree, xml_declaration=True, encoding="UTF-8")
    return data


def _write_xml_container(xml: bytes, container: str, work: Path) -> Path:
    if container == "folder":
        d = work / "md_folder"
        d.mkdir()
        (d / "modelDescription.xml").write_bytes(xml)
        return d
    if container == "xml":
        p = work / "modelDescription.xml"
        p.write_bytes(xml)
        return p
    p = work / "md.fmu"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", xml)
    return p


def run_xml(case, seeds: Seeds, work: Path):
    from eecosim.engine.loader import read_description

    i, mutations, container = case
    xml = mutate_xml(seeds.xmls[i % len(seeds.xmls)], mutations)
    path = _write_xml_container(xml, container, work)
    return expect(lambda: read_description(path), [str(path)], f"read_description({container}) {mutations!r:.300}")


# ---------------------------------------------------------------------------------------- FMU archives

archive_mutation = st.one_of(
    st.tuples(st.just("rename"), st.integers(0, 10 ** 6), st.one_of(st.sampled_from(ODD_NAMES), st.text(max_size=20))),
    st.tuples(st.just("dup_entry"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("drop_entry"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("mode"), st.integers(0, 10 ** 6), st.sampled_from([0o120777, 0o060644, 0o010644, 0o140755, 0o040755, 0o100000, 0o170777])),
    st.tuples(st.just("encrypt_flag"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("add_entry"), st.one_of(st.sampled_from(ODD_NAMES), st.text(max_size=20)), st.binary(max_size=64)),
    st.tuples(st.just("xml"), st.lists(xml_mutation, min_size=1, max_size=2)),
    st.tuples(st.just("stored"), st.booleans()),
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(1, 255), st.booleans()),
    st.tuples(st.just("zero"), st.floats(0, 1), st.integers(1, 64)),
    st.tuples(st.just("append"), st.binary(min_size=1, max_size=64)),
    st.tuples(st.just("prepend"), st.binary(min_size=1, max_size=64)),
    st.tuples(st.just("method"), st.integers(0, 10 ** 6), st.sampled_from([1, 6, 9, 12, 14, 93, 95, 99, 0xFFFF])),
)

archive_case = st.tuples(st.integers(0, 10 ** 6), st.lists(archive_mutation, min_size=1, max_size=4),
                         st.sampled_from(["check_archive", "read_description", "preflight_fmu", "extract_fmu"]))

_ENTRY_LEVEL = ("rename", "dup_entry", "drop_entry", "mode", "encrypt_flag", "add_entry", "xml", "stored")


_ENTRIES: dict = {}   # (path, size, mtime) -> the seed archive's (ZipInfo, data) entries, read once per process


def _seed_entries(fmu: Path) -> list:
    """The entries of the seed archive ``fmu``, each ZipInfo a fresh copy (the mutations change them)."""
    st = os.stat(fmu)
    key = (str(fmu), st.st_size, st.st_mtime_ns)
    if key not in _ENTRIES:
        with zipfile.ZipFile(fmu) as zf:
            _ENTRIES[key] = [(i, zf.read(i)) for i in zf.infolist()]
    return [(copy.copy(i), data) for i, data in _ENTRIES[key]]


def mutate_archive(fmu: Path, mutations, out: Path) -> Path:
    """Write the FMU ``fmu`` after ``mutations`` to ``out``: entry-level ones rewrite the zip, byte-level ones
    then change its bytes. Deflated entries are written at compression level 1: the same format as the builders'
    level 6 (the loader's inflate cannot tell), several times faster on the native FMUs' 1 MB of binaries."""
    entries = _seed_entries(fmu)
    compress = zipfile.ZIP_DEFLATED
    for m in mutations:
        kind = m[0]
        if kind not in _ENTRY_LEVEL or not entries and kind != "add_entry":
            continue
        j = m[1] % len(entries) if isinstance(m[1], int) and entries else 0
        if kind == "rename":
            info, data = entries[j]
            new = zipfile.ZipInfo(m[2] or "x", info.date_time)
            new.external_attr = info.external_attr
            entries[j] = (new, data)
        elif kind == "dup_entry":
            entries.append(entries[j])
        elif kind == "drop_entry":
            del entries[j]
        elif kind == "mode":
            entries[j][0].external_attr = m[2] << 16
        elif kind == "encrypt_flag":
            entries[j][0].flag_bits |= 0x1
        elif kind == "add_entry":
            entries.append((zipfile.ZipInfo(m[1] or "y"), m[2]))
        elif kind == "xml":
            for k, (info, data) in enumerate(entries):
                if info.filename == "modelDescription.xml":
                    entries[k] = (info, mutate_xml(data, m[1]))
        elif kind == "stored":
            compress = zipfile.ZIP_STORED if m[1] else zipfile.ZIP_DEFLATED
    buf = io.BytesIO()
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                 # zipfile warns about duplicate names
        with zipfile.ZipFile(buf, "w", compress) as zf:
            for info, data in entries:
                info.compress_type = compress
                try:
                    zf.writestr(info, data, compresslevel=1)   # a ZipInfo keeps its own level, not the file's
                except (ValueError, UnicodeEncodeError):
                    continue
    data = bytearray(buf.getvalue())
    for m in mutations:
        kind = m[0]
        n = len(data)
        if kind == "truncate":
            del data[int(m[1] * n):]
        elif kind == "flip" and n:
            # half of the flips hit the last 2 KiB: the central directory, where the listing lives
            i = (n - 1 - int(m[1] * min(n - 1, 2048))) if m[3] else min(int(m[1] * n), n - 1)
            data[i] ^= m[2]
        elif kind == "zero" and n:
            i = min(int(m[1] * n), n - 1)
            data[i:i + m[2]] = bytes(len(data[i:i + m[2]]))
        elif kind == "append":
            data += m[1]
        elif kind == "prepend":
            data[:0] = m[1]
        elif kind == "method":        # an unknown compression method in one central directory record
            heads = [x.start() for x in re.finditer(rb"PK\x01\x02", bytes(data))]
            if heads:
                h = heads[m[1] % len(heads)]
                data[h + 10:h + 12] = m[2].to_bytes(2, "little")
    out.write_bytes(bytes(data))
    return out


def run_archive(case, seeds: Seeds, work: Path):
    from eecosim.engine.loader import check_archive, extract_fmu, preflight_fmu, read_description

    i, mutations, target = case
    src = seeds.fmus[i % len(seeds.fmus)]
    path = mutate_archive(src, mutations, work / src.name)
    what = f"{target}({src.name}) {mutations!r:.300}"
    if target == "check_archive":
        return expect(lambda: check_archive(path), [str(path)], what)
    if target == "read_description":
        return expect(lambda: read_description(path), [str(path)], what)
    if target == "preflight_fmu":
        return expect(lambda: preflight_fmu(path), [str(path)], what)
    dest = work / "extract"
    dest.mkdir()
    result = expect(lambda: extract_fmu(path, str(dest)), [str(path)], what)
    if isinstance(result, str):
        shutil.rmtree(result)
    elif os.listdir(dest):
        raise Broken(f"{what}: extraction failed but left {os.listdir(dest)} in the target folder")
    return result


# --------------------------------------------------------------------------------------------- system TOML

toml_scalar = st.one_of(st.sampled_from(WEIRD_VALUES[:30]), st.text(max_size=12), st.booleans(),
                        st.integers(-2 ** 70, 2 ** 70), st.floats(allow_nan=True, allow_infinity=True),
                        st.sampled_from([0, 1, -1, 1e-3, 1e-12, 1e300, 0.1, 2 ** 63, 1.45, 1e-10]),
                        st.dates(), st.datetimes(), st.times())
toml_value = st.recursive(toml_scalar, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=10)

SYSTEM_KEYS = ["system", "components", "connections", "record", "events", "system.step", "system.stop_time",
               "system.start_time", "system.algorithm", "system.order", "system.extrapolation", "system.coupling",
               "system.strict", "system.bounds", "system.max_retries", "system.adaptive", "system.adaptive.watch",
               "system.adaptive.tolerance", "system.adaptive.min_step", "system.name", "record.variables",
               "record.interval", "components.robot", "components.ee", "components.robot.fmu",
               "components.robot.step", "components.robot.parameters", "components.ee.parameters.N",
               "components.robot.parameters.V_c", "components.ee.signals", "components.ee.fmu", "components.x",
               "connections.0", "connections.3", "connections.3.from", "connections.3.coupling",
               "connections.3.gain", "connections.3.derivative", "events.0", "events.0.time", "events.0.set",
               "foo", "system.foo"]

toml_mutation = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(SYSTEM_KEYS), toml_value),
    st.tuples(st.just("del"), st.sampled_from(SYSTEM_KEYS)),
)

toml_case = st.one_of(
    st.tuples(st.just("mutate"), st.lists(toml_mutation, min_size=1, max_size=5)),
    st.tuples(st.just("random"), st.dictionaries(st.sampled_from(["system", "components", "connections",
                                                                  "record", "events", "x"]), toml_value,
                                                 max_size=5)),
)


def _set_path(data, key: str, value, delete: bool = False) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        if isinstance(node, list):
            idx = int(p) if p.isdigit() else 0
            if idx >= len(node):
                return
            node = node[idx]
        elif isinstance(node, dict):
            if p not in node or not isinstance(node[p], (dict, list)):
                if delete:
                    return
                node[p] = {}
            node = node[p]
        else:
            return
    last = parts[-1]
    if isinstance(node, list):
        idx = int(last) if last.isdigit() else 0
        if idx < len(node):
            if delete:
                del node[idx]
            else:
                node[idx] = value
        elif not delete:
            node.append(value)
    elif isinstance(node, dict):
        if delete:
            node.pop(last, None)
        else:
            node[last] = value


def make_system_dict(case, seeds: Seeds) -> dict:
    if case[0] == "random":
        return copy.deepcopy(case[1])
    data = copy.deepcopy(seeds.system)
    data.setdefault("events", [{"time": 0.5, "set": {"robot.V_c": 0.04}}])
    for m in case[1]:
        _set_path(data, m[1], m[2] if m[0] == "set" else None, delete=m[0] == "del")
    return data


def run_toml(case, seeds: Seeds, work: Path):
    from eecosim.engine.formats.toml import system_from_dict

    data = make_system_dict(case, seeds)
    source = str(work / "fuzz_system.toml")
    return expect(lambda: system_from_dict(data, source), [source], f"system_from_dict {case!r:.300}")


text_mutation = st.one_of(
    st.tuples(st.just("del_line"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("dup_line"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("swap_lines"), st.integers(0, 10 ** 6), st.integers(0, 10 ** 6)),
    st.tuples(st.just("insert"), st.floats(0, 1), st.one_of(
        st.sampled_from(["[", "]", "{", "}", "=", '"', "'''", '"""', "\\", "#", "\n", "[system]\n", "[[events]]\n",
                         "nan", "inf", "1979-05-27T07:32:00Z", "0x1F", "1e999", "\x00", "\x7f", "\u2028",
                         "[components.robot]\n", "a.b.c = 1\n", "step = -1\n", "stop_time = 1e308\n",
                         "events = 3\n", "\r", "\ufeff"]),
        st.text(max_size=10))),
    st.tuples(st.just("replace_value"), st.integers(0, 10 ** 6), st.sampled_from(
        ["nan", "-inf", "0", "-0.001", "1e-300", '"0.5"', "[]", "{}", "true", "1979-05-27", "9" * 400, "'x'"])),
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(1, 255)),
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("encoding"), st.sampled_from(["utf-16", "latin-1-accent", "invalid-utf8", "utf-8-sig", "cp500"])),
)

toml_text_case = st.lists(text_mutation, min_size=1, max_size=4)


def mutate_text(text: str, mutations) -> bytes:
    lines = text.split("\n")
    enc = None
    for m in mutations:
        kind = m[0]
        if kind == "del_line" and lines:
            del lines[m[1] % len(lines)]
        elif kind == "dup_line" and lines:
            j = m[1] % len(lines)
            lines.insert(j, lines[j])
        elif kind == "swap_lines" and lines:
            a, b = m[1] % len(lines), m[2] % len(lines)
            lines[a], lines[b] = lines[b], lines[a]
        elif kind == "insert":
            t = "\n".join(lines)
            i = int(m[1] * len(t))
            lines = (t[:i] + m[2] + t[i:]).split("\n")
        elif kind == "replace_value":
            idx = [k for k, line in enumerate(lines) if "=" in line]
            if idx:
                k = idx[m[1] % len(idx)]
                lines[k] = lines[k].split("=", 1)[0] + "= " + m[2]
        elif kind == "encoding":
            enc = m[1]
    data = "\n".join(lines).encode("utf-8", "surrogatepass")
    for m in mutations:
        if m[0] == "flip" and data:
            i = min(int(m[1] * len(data)), len(data) - 1)
            data = data[:i] + bytes([data[i] ^ m[2]]) + data[i + 1:]
        elif m[0] == "truncate":
            data = data[:int(m[1] * len(data))]
    if enc == "utf-16":
        data = data.decode("utf-8", "replace").encode("utf-16")
    elif enc == "cp500":
        data = data.decode("utf-8", "replace").encode("cp500", "replace")
    elif enc == "latin-1-accent":
        data = data.replace(b'name = "', b'name = "\xe9', 1)
    elif enc == "invalid-utf8":
        data = data.replace(b"#", b"#\xff\xfe", 1) + b"\n# \xc3\n"
    elif enc == "utf-8-sig":
        data = b"\xef\xbb\xbf" + data
    return data


def run_toml_text(case, seeds: Seeds, work: Path):
    from eecosim.engine.formats.toml import load_toml

    path = work / "fuzz_system.toml"
    path.write_bytes(mutate_text(seeds.system_toml, case))
    return expect(lambda: load_toml(path), [str(path)], f"load_toml {case!r:.300}")


# ------------------------------------------------------------------------------------------ scenario events

event_time = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10 ** 20),
                       st.sampled_from([0.0, 0.5, 0.0005, 1.45, 1.4499999, 1e-12, -0.0, 0.1 + 0.2]),
                       st.text(max_size=5), st.booleans(), st.none(), st.lists(st.floats(), max_size=2))
event_key = st.one_of(st.sampled_from(["robot.V_c", "ee.N", "ee.mu", "robot.x_r", "ee.x_r", "robot.F_robot",
                                       "nodot", "", ".", "robot.", ".V_c", "a.b.c", "robot.V_c.x", "ROBOT.v_c",
                                       "ee.sensor", "robot.DT"]), st.text(max_size=10))
event_value = st.one_of(toml_scalar, st.lists(st.floats(), max_size=2), st.dictionaries(st.text(max_size=3),
                                                                                      st.floats(), max_size=2))
event_item = st.one_of(
    st.fixed_dictionaries({"time": st.sampled_from([0.0, 0.5, 0.0005, 0.001, 1.0, 1.449, 0.25]),   # mostly valid
                           "set": st.dictionaries(st.sampled_from(["robot.V_c", "ee.mu", "robot.DT", "ee.N",
                                                                   "robot.m_r", "ee.k_b"]),
                                                  st.one_of(st.floats(-10, 10), st.integers(-3, 3)),
                                                  min_size=1, max_size=3)}),
    st.fixed_dictionaries({"time": event_time, "set": st.dictionaries(event_key, event_value, max_size=3)}),
    st.dictionaries(st.sampled_from(["time", "set", "at", "sets", "value"]), toml_value, max_size=3),
    toml_scalar)
events_case = st.one_of(st.lists(event_item, max_size=6), toml_value)


def run_events(case, seeds: Seeds, work: Path):
    from eecosim.engine.formats.toml import system_from_dict

    data = copy.deepcopy(seeds.system)
    data["events"] = copy.deepcopy(case)
    source = str(work / "fuzz_events.toml")

    def load():
        system = system_from_dict(data, source)
        from eecosim.engine.manipulators import ScenarioPlayer

        system.scenario_warnings()
        ScenarioPlayer.of(system)
        return system

    return expect(load, [source], f"events {case!r:.300}")


# --------------------------------------------------------------------------------------------------- SSP

ssp_case = st.tuples(st.sampled_from(["ssd", "ssp"]), st.lists(xml_mutation, max_size=3),
                     st.lists(archive_mutation.filter(lambda m: m[0] not in ("xml",)), max_size=2),
                     st.one_of(st.none(), st.sampled_from([1e-3, 0.0, -1.0, float("nan"), 1e300, 3e-4])),
                     st.one_of(st.none(), st.sampled_from([0.01, 0.0, -1.0, float("inf"), 1e-9])))


def run_ssp(case, seeds: Seeds, work: Path):
    from eecosim.engine.formats.ssp import load_ssp

    kind, xml_mutations, archive_mutations, step, stop = case
    xml = mutate_xml(seeds.ssd, xml_mutations) if xml_mutations else seeds.ssd
    if kind == "ssd":
        path = work / "fuzz.ssd"
        path.write_bytes(xml)
    else:
        plain = work / "plain.ssp"
        with zipfile.ZipFile(plain, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml)
            zf.writestr("resources/readme.txt", b"fuzz")
        path = mutate_archive(plain, archive_mutations, work / "fuzz.ssp") if archive_mutations else plain
    extract = work / "ssp_extract"
    extract.mkdir()
    return expect(lambda: load_ssp(path, step, stop, extract_dir=extract), [str(path)],
                  f"load_ssp({kind}, step={step}, stop={stop}) {xml_mutations!r:.200} {archive_mutations!r:.100}")


# ----------------------------------------------------------------------------------------- --points CSVs

csv_cell = st.one_of(st.sampled_from(["0.1", "1", "-2.5e-3", "", " ", "nan", "inf", "-inf", "1e400", "1e-400",
                                      "abc", '"1"', '"a,b"', "1,5", "0x10", "1_0", "١", "\u00a0", "−1", "\x00",
                                      '"', "''", "x" * 200000, "#", "1" * 5000, "True", "None"]),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=8))
csv_row = st.lists(csv_cell, max_size=5)
points_case = st.tuples(
    st.lists(st.one_of(st.sampled_from(["V_c", "DT", "mu", "", " ", "V_c", '"q"', "#c", "a b", "ü"]),
                       st.text(max_size=6)), max_size=5),
    st.lists(csv_row, max_size=6),
    st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "latin-1", "invalid", "crlf", "cr", "nul"]),
    st.sampled_from([",", ";", "\t", ", "]))


def points_bytes(case) -> bytes:
    header, rows, enc, sep = case
    lines = [sep.join(header)] + [sep.join(r) for r in rows]
    text = "\n".join(lines) + "\n"
    if enc == "crlf":
        return text.encode("utf-8", "surrogatepass").replace(b"\n", b"\r\n")
    if enc == "cr":
        return text.encode("utf-8", "surrogatepass").replace(b"\n", b"\r")
    if enc == "invalid":
        return b"\xff\xfe\xc3" + text.encode("utf-8", "surrogatepass")
    if enc == "nul":
        return text.encode("utf-8", "surrogatepass").replace(b",", b"\x00,", 1)
    if enc == "latin-1":
        return text.encode("latin-1", "replace")
    return text.encode(enc, "surrogatepass") if enc != "utf-16" else text.encode("utf-16", "replace")


def run_points(case, seeds: Seeds, work: Path):
    from eecosim.studies.grid import points_from_csv

    path = work / "points.csv"
    path.write_bytes(points_bytes(case))
    return expect(lambda: points_from_csv(path), [str(path)], f"points_from_csv {case!r:.300}")


# ----------------------------------------------------------------------------------------- --grid items

grid_number = st.one_of(st.sampled_from(["0", "0.05", "-1", "1e308", "-1e308", "1e-320", "nan", "inf", "", " ",
                                         "1,5", "0x1", "1_0", "abc", "99999999999999999999", "2", "11", "-3",
                                         "1000001", "3.5", "1e6"]),
                        st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=5))
grid_item = st.one_of(
    st.builds(lambda n, a, b, c: f"{n}={a}:{b}:{c}", st.sampled_from(["V_c", "m_t", "", " ", "V_c"]),
              grid_number, grid_number, grid_number),
    st.builds(lambda n, vs: f"{n}={','.join(vs)}", st.sampled_from(["V_c", "mu", "x"]),
              st.lists(grid_number, max_size=5)),
    st.text(max_size=20))
grid_case = st.lists(grid_item, max_size=5)


def run_grid(case, seeds: Seeds, work: Path):
    from eecosim.studies.grid import grid_points, parse_grid

    def load():
        grid = parse_grid(case)
        return grid_points(grid)

    return expect(load, [], f"parse_grid {case!r:.300}")


# ------------------------------------------------------------------------------------------------- all

KINDS = {"xml": (xml_case, run_xml), "archive": (archive_case, run_archive), "toml": (toml_case, run_toml),
         "toml_text": (toml_text_case, run_toml_text), "events": (events_case, run_events),
         "ssp": (ssp_case, run_ssp), "points": (points_case, run_points), "grid": (grid_case, run_grid)}


def leftover_temp(before: set[str]) -> list[str]:
    """Our temporary folders (eecosim-*) in the system temporary folder that were not there ``before``."""
    return sorted(n for n in os.listdir(tempfile.gettempdir()) if n.startswith("eecosim") and n not in before)


def run_case(kind: str, case, seeds: Seeds, base: Path):
    """Run one case of ``kind`` in a fresh folder under ``base`` (removed after); Broken if the promise broke."""
    work = Path(tempfile.mkdtemp(prefix="case-", dir=base))
    before = set(n for n in os.listdir(tempfile.gettempdir()) if n.startswith("eecosim"))
    try:
        result = KINDS[kind][1](case, seeds, work)
        left = leftover_temp(before)
        if left:
            raise Broken(f"{kind} case {case!r:.200} left temporary folders {left}")
        return result
    finally:
        shutil.rmtree(work, ignore_errors=True)
