"""Units of FMU variables, for converting values along a connection (e.g. mm -> m, kN -> N, ms -> s).

A unit is read from the modelDescription: the variable's ``unit`` (or its declaredType's), resolved through the
FMU's ``<UnitDefinitions>`` (BaseUnit exponents, factor and offset) when the FMU defines it there, and otherwise
parsed from its name: products and quotients of prefixed symbols with integer powers, e.g. ``m``, ``mm/s``,
``m/s^2``, ``mm/s2``, ``N.s/m``, ``kN``, ``ms``, ``kg.m2``, ``1``.

:func:`conversion` gives (factor, offset) with ``value_dst = factor * value_src + offset``, or raises
:class:`UnitError` when the two units measure different quantities (m -> N).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

# SI base dimensions, in the order of FMI's BaseUnit attributes
DIMS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitError(ValueError):
    """A unit string cannot be read, or two units are not of the same quantity."""


@dataclass(frozen=True)
class Unit:
    """``value_SI = factor * value + offset``; ``dims``: exponents of kg, m, s, A, K, mol, cd, rad."""

    name: str
    factor: float
    offset: float
    dims: tuple[int, ...]

    def describe(self) -> str:
        parts = [f"{d}^{e}" if e != 1 else d for d, e in zip(DIMS, self.dims) if e]
        return ".".join(parts) or "1"


def _dims(**kw) -> tuple[int, ...]:
    return tuple(kw.get(d, 0) for d in DIMS)


# symbol -> (factor to SI, dims); prefixes are applied to these
_SYMBOLS: dict[str, tuple[float, tuple[int, ...]]] = {
    "m": (1.0, _dims(m=1)),
    "g": (1e-3, _dims(kg=1)),
    "s": (1.0, _dims(s=1)),
    "min": (60.0, _dims(s=1)),
    "h": (3600.0, _dims(s=1)),
    "N": (1.0, _dims(kg=1, m=1, s=-2)),
    "Pa": (1.0, _dims(kg=1, m=-1, s=-2)),
    "J": (1.0, _dims(kg=1, m=2, s=-2)),
    "W": (1.0, _dims(kg=1, m=2, s=-3)),
    "Hz": (1.0, _dims(s=-1)),
    "A": (1.0, _dims(A=1)),
    "V": (1.0, _dims(kg=1, m=2, s=-3, A=-1)),
    "K": (1.0, _dims(K=1)),
    "mol": (1.0, _dims(mol=1)),
    "cd": (1.0, _dims(cd=1)),
    "rad": (1.0, _dims(rad=1)),
    "deg": (math.pi / 180.0, _dims(rad=1)),
}
_PREFIXES = {"G": 1e9, "M": 1e6, "k": 1e3, "h": 1e2, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6,
             "μ": 1e-6, "n": 1e-9}
_FACTOR = re.compile(r"^([A-Za-zµμ]+)(?:\^?(-?\d+))?$")


def _symbol(sym: str, text: str) -> tuple[float, tuple[int, ...]]:
    if sym in _SYMBOLS:
        return _SYMBOLS[sym]
    if len(sym) > 1 and sym[0] in _PREFIXES and sym[1:] in _SYMBOLS:
        f, d = _SYMBOLS[sym[1:]]
        return _PREFIXES[sym[0]] * f, d
    if len(sym) > 2 and sym[:2] == "da" and sym[2:] in _SYMBOLS:  # pragma: no cover - rare
        f, d = _SYMBOLS[sym[2:]]
        return 10.0 * f, d
    raise UnitError(f"unknown unit symbol {sym!r} in {text!r}")


def parse_unit(text: str) -> Unit:
    """A :class:`Unit` from its name (see the module docstring for the syntax)."""
    s = str(text).strip()
    if s in ("", "1", "-"):
        return Unit(s or "1", 1.0, 0.0, _dims())
    if s == "degC":
        return Unit(s, 1.0, 273.15, _dims(K=1))
    factor, dims = 1.0, [0] * len(DIMS)
    # split into factors keeping the operator before each: a.b/c.d means a*b/(c)*d? Use the common reading:
    # everything after a '/' is in the denominator until the next '/', '.' and '*' multiply.
    tokens = re.split(r"([./*])", s.replace(" ", ""))
    sign = 1
    denominator = False
    for tok in tokens:
        if tok == "/":
            denominator = True
            continue
        if tok in (".", "*"):
            continue
        if not tok:
            raise UnitError(f"cannot read unit {text!r}")
        if tok == "1":
            continue
        mt = _FACTOR.match(tok)
        if not mt:
            raise UnitError(f"cannot read unit {text!r} (at {tok!r})")
        sym, power = mt.group(1), int(mt.group(2) or 1)
        sign = -1 if denominator else 1
        f, d = _symbol(sym, s)
        factor *= f ** (sign * power)
        for i, e in enumerate(d):
            dims[i] += sign * power * e
    return Unit(s, factor, 0.0, tuple(dims))


def unit_of(name: str | None, definitions: dict[str, Unit] | None = None) -> Unit | None:
    """The unit called ``name``: from the FMU's definitions when there, else parsed; None when undeclared."""
    if name is None or str(name).strip() == "":
        return None
    if definitions and name in definitions:
        return definitions[name]
    return parse_unit(name)


def definitions_from_model_description(md) -> dict[str, Unit]:
    """The FMU's ``<UnitDefinitions>`` that carry a BaseUnit, by name (fmpy model description)."""
    out = {}
    for u in getattr(md, "unitDefinitions", None) or []:
        bu = getattr(u, "baseUnit", None)
        if bu is None:
            continue
        dims = tuple(int(getattr(bu, d, 0) or 0) for d in DIMS)
        out[u.name] = Unit(u.name, float(getattr(bu, "factor", 1.0) or 1.0), float(getattr(bu, "offset", 0.0) or 0.0),
                           dims)
    return out


def conversion(src: Unit, dst: Unit) -> tuple[float, float]:
    """(factor, offset) with value_dst = factor * value_src + offset; UnitError for different quantities."""
    if src.dims != dst.dims:
        raise UnitError(f"unit {src.name!r} ({src.describe()}) cannot be converted to {dst.name!r} "
                        f"({dst.describe()}): different quantities")
    factor = src.factor / dst.factor
    offset = (src.offset - dst.offset) / dst.factor
    return factor, offset


def per_second(u: Unit) -> Unit:
    """The unit of the time derivative of a quantity in ``u`` (``u/s``)."""
    d = list(u.dims)
    d[DIMS.index("s")] -= 1
    return Unit(f"{u.name}/s", u.factor, 0.0, tuple(d))


def si_unit(u: Unit) -> Unit:
    """The coherent SI unit of the quantity ``u`` measures (factor 1, offset 0)."""
    return Unit(u.describe(), 1.0, 0.0, u.dims)
