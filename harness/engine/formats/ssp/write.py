"""SSP export: :func:`save_ssp` writes a System (with its FMUs) as an ``.ssp`` archive, schema-checked."""

from __future__ import annotations

import math
import os
import re
import tempfile
import zipfile
from pathlib import Path
from typing import Any
from urllib.parse import quote

from lxml import etree

from harness.engine.errors import ConnectionSpecError, SystemFileError
from harness.engine.system import Connection, System
import harness.engine.formats.ssp.common as common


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
    kind = causality if causality in common.CONNECTOR_KINDS else usage
    if usage == "input" and kind not in ("input", "inout"):
        raise ConnectionSpecError(f"{what}: variable {var!r} has causality {causality!r}, it cannot receive a "
                                  f"connection")
    if usage == "output" and kind not in ("output", "calculatedParameter", "inout"):
        if causality in ("input", "parameter"):
            raise ConnectionSpecError(f"{what}: variable {var!r} has causality {causality!r}, it cannot be the "
                                      f"source of a connection")
        kind = "output"
    if usage == "parameter" and kind not in common.CONNECTOR_KINDS:
        kind = "parameter"
    return kind, common._TYPE_TO_SSC.get(vtype)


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
        common._sub(param, common.SSV_NS, "Boolean", value="true" if value else "false")
    elif kind == "Integer":
        if not common._INT32[0] <= int(value) <= common._INT32[1]:
            raise SystemFileError(f"{what}: parameter {name!r} = {value!r} does not fit an SSP Integer (32 bit)")
        common._sub(param, common.SSV_NS, "Integer", value=str(int(value)))
    elif kind == "Real":
        common._sub(param, common.SSV_NS, "Real", value=common._fmt_float(value))
    else:
        common._sub(param, common.SSV_NS, "String", value=common._text(value, f"{what}: parameter {name!r}"))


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

    root = etree.Element(common._q(common.SSD_NS, "SystemStructureDescription"), nsmap=common.NSMAP)
    root.set("version", "1.0")
    root.set("name", common._text(system.name, "system name"))
    root.set("generationTool", "eecosim")
    sys_el = common._sub(root, common.SSD_NS, "System", name=system.name)
    elements = common._sub(sys_el, common.SSD_NS, "Elements")
    for c in system.components:
        md = mds[c.name]
        el = common._sub(elements, common.SSD_NS, "Component", name=c.name,
                         type=common.FMU_MIME, source=sources[c.name])
        if md is not None:
            el.set("implementation", "CoSimulation")
        if conn_of[c.name]:
            cs = common._sub(el, common.SSD_NS, "Connectors")
            for var, (kind, ssc_type) in conn_of[c.name].items():
                con = common._sub(cs, common.SSD_NS, "Connector", name=var, kind=kind)
                if ssc_type:
                    common._sub(con, common.SSC_NS, ssc_type)
        if c.parameters:
            pb = common._sub(common._sub(el, common.SSD_NS, "ParameterBindings"), common.SSD_NS, "ParameterBinding")
            # one name for every component's set: hosts that apply parameter sets by name (Ecos:
            # --parameterSet initialValues) then apply them all
            ps = common._sub(common._sub(pb, common.SSD_NS, "ParameterValues"), common.SSV_NS, "ParameterSet", version="1.0",
                      name=common.PARAMETER_SET)
            params = common._sub(ps, common.SSV_NS, "Parameters")
            for pname, value in c.parameters.items():
                md_type = common._TYPE_TO_SSC.get(md[pname][0]) if md and pname in md else None
                _parameter_xml(common._sub(params, common.SSV_NS, "Parameter", name=pname), pname, value, md_type,
                               f"{w}component {c.name!r}")
        if c.step is not None or c.signals:
            ca = common._annotation(el, "Component")
            if c.step is not None:
                ca.set("step", common._fmt_float(c.step))
            if c.signals:
                ca.set("signals", ";".join(f"{k}={v}" for k, v in c.signals.items()))
    if system.connections:
        conns = common._sub(sys_el, common.SSD_NS, "Connections")
        for cn in system.connections:
            ce = common._sub(conns, common.SSD_NS, "Connection", startElement=cn.src, startConnector=cn.src_var,
                      endElement=cn.dst, endConnector=cn.dst_var)
            opts = {k: getattr(cn, k) for k in Connection.OPTIONS if getattr(cn, k) is not None}
            if cn.gain is not None or cn.offset is not None or cn.negate:
                # for other tools; ours reads the exact options from the annotation
                factor = (-1.0 if cn.negate else 1.0) * (1.0 if cn.gain is None else cn.gain)
                common._sub(ce, common.SSC_NS, "LinearTransformation", factor=common._fmt_float(factor),
                     offset=common._fmt_float(0.0 if cn.offset is None else cn.offset))
            if opts:
                a = common._annotation(ce, "Connection")
                for k, v in opts.items():
                    if isinstance(v, bool):
                        a.set(k, "true" if v else "false")
                    elif isinstance(v, float):
                        a.set(k, common._fmt_float(v))
                    else:
                        a.set(k, common._text(v, f"{w}connection {cn}: {k}"))
    a = common._annotation(sys_el, "System")
    a.set("step", common._fmt_float(system.step))
    a.set("algorithm", common._text(system.algorithm, "algorithm"))
    a.set("extrapolation", str(int(system.extrapolation)))
    a.set("coupling", common._text(system.coupling, "coupling"))
    if system.early_return is not True:
        a.set("early_return", "false")
    if system.order is not None:
        order = common._sub(a, common.EECOSIM_NS, "Order")
        for n in system.order:
            common._sub(order, common.EECOSIM_NS, "Element", name=n)
    if system.adaptive is not None:
        ad = common._sub(a, common.EECOSIM_NS, "Adaptive", tolerance=common._fmt_float(system.adaptive.tolerance),
                  min_step=common._fmt_float(system.adaptive.min_step))
        for s in system.adaptive.watch:
            common._sub(ad, common.EECOSIM_NS, "Watch", signal=s)
    if system.record_variables is not None or system.record_interval is not None:
        rec = common._sub(a, common.EECOSIM_NS, "Record")
        if system.record_interval is not None:
            rec.set("interval", common._fmt_float(system.record_interval))
        if system.record_variables is not None:
            vs = common._sub(rec, common.EECOSIM_NS, "Variables")
            for v in system.record_variables:
                common._sub(vs, common.EECOSIM_NS, "Variable", name=v)
    common._sub(root, common.SSD_NS, "DefaultExperiment", startTime=common._fmt_float(system.start_time),
         stopTime=common._fmt_float(system.stop_time))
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
    root = common._parse_xml(xml, where)
    checks = [(root, "SystemStructureDescription.xsd")]
    checks += [(ps, "SystemStructureParameterValues.xsd") for ps in root.iter(common._q(common.SSV_NS, "ParameterSet"))]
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
        validate_ssd(xml, f"{path} ({common.SSD_ENTRY})" if suffix == ".ssp" else str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            if suffix == ".ssd":
                f.write(xml)
            else:
                with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
                    zf.writestr(common.SSD_ENTRY, xml)
                    for arcname, file in resources.values():
                        zf.write(file, arcname)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
