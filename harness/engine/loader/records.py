"""A checked model description as plain data, and back as objects of our own (issue 25: a run without fmpy).

:func:`eecosim.engine.loader.read_description` gives fmpy's ModelDescription (an attrs class) after every check
of :mod:`.description`; reading it needs lxml, the XSD schemas and fmpy (whose package import brings NumPy). The
set-up cache (:func:`eecosim.engine.loader.cache.description`) keeps what it found, by the SHA-256 of the
``modelDescription.xml`` bytes, as JSON (:func:`to_plain`): every object of the description with its fields, by
class name, shared objects (a variable's declared type, the variable an output names) and cycles kept as
references. :func:`from_plain` rebuilds the graph as :class:`Record` objects: the same attribute names and
values, bit for bit (JSON writes floats as ``repr``), ``guid``/``modelIdentifier``/``fmiMajorVersion`` as fmpy's
ModelDescription has them, and the fields our reader adds (``fmi_major``, ``bundle``, ``bundle_hash``,
``pythonfmu``, ``warnings``). The objects are not fmpy's classes: nothing of the harness asks for those.
"""

from __future__ import annotations

FORMAT = 2      # of the plain data (part of the cache key)

_PY_TYPES = {"float": float, "int": int, "bool": bool, "str": str, "bytes": bytes}


class NotPlain(TypeError):
    """A value :func:`to_plain` cannot write (the description is then used as it is, not cached)."""


def to_plain(md) -> dict:
    """The description ``md`` (fmpy's attrs objects) as JSON-able data: ``{"classes": {class: [field, ...]},
    "objects": [[class, [value, ...]], ...], "root": 0}``, each object's values in its class's field order; a
    value is None, bool, int, float, str, a list of values, ``{"$o": i}`` (the i-th object), ``{"$t": [...]}`` (a
    tuple) or ``{"$py": name}`` (a Python type); NotPlain for anything else."""
    import attrs

    classes: dict[str, list[str]] = {}
    objects: list = []
    index: dict[int, int] = {}
    keep = []          # the objects seen, alive while their ids are keys

    def value(v):
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        if isinstance(v, list):
            return [value(x) for x in v]
        if isinstance(v, tuple):
            return {"$t": [value(x) for x in v]}
        if isinstance(v, type) and _PY_TYPES.get(v.__name__) is v:
            return {"$py": v.__name__}
        if attrs.has(type(v)):
            i = index.get(id(v))
            if i is None:
                i = index[id(v)] = len(objects)
                keep.append(v)
                name = type(v).__name__
                fields = [a.name for a in attrs.fields(type(v))]
                if classes.setdefault(name, fields) != fields:
                    raise NotPlain(f"two classes named {name}")
                entry: list = [name, None]
                objects.append(entry)
                entry[1] = [value(getattr(v, f)) for f in fields]
            return {"$o": i}
        raise NotPlain(f"{type(v).__name__} value {v!r}")

    value(md)
    return {"format": FORMAT, "classes": classes, "objects": objects, "root": 0}


class Record:
    """One object of a model description rebuilt from plain data: its fields as attributes."""

    def __repr__(self) -> str:
        name = self.__dict__.get("name") or self.__dict__.get("modelName")
        return f"{type(self).__name__}({name!r})" if name is not None else f"{type(self).__name__}()"


class Description(Record):
    """The model description (fmpy's ModelDescription's fields and properties, and ours)."""

    @property
    def guid(self):
        return self.instantiationToken

    @guid.setter
    def guid(self, value):
        self.instantiationToken = value

    @property
    def fmiMajorVersion(self) -> int:
        return int(self.fmiVersion.split(".")[0])

    @property
    def modelIdentifier(self) -> str:
        ids = [i.modelIdentifier for i in (self.modelExchange, self.coSimulation,
                                           getattr(self, "scheduledExecution", None)) if i]
        if not ids:
            raise Exception("Model description does not define any model identifiers.")
        if not all(ids[0] == i for i in ids):
            raise Exception("Model description defines different model identifiers.")
        return ids[0]


_CLASSES: dict[str, type] = {}


def _class(name: str) -> type:
    if name in ("ModelDescription", "Description"):
        return Description
    cls = _CLASSES.get(name)
    if cls is None:
        cls = _CLASSES[name] = type(name, (Record,), {"__module__": __name__})
    return cls


def from_plain(data: dict):
    """The description of :func:`to_plain`'s ``data`` as :class:`Record` objects (ValueError if it is not such
    data)."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError("not a model description of this format")
    classes, entries = data["classes"], data["objects"]
    made = [object.__new__(_class(name)) for name, _ in entries]

    def value(v):
        if type(v) is list:
            return [value(x) if type(x) in (list, dict) else x for x in v]
        if "$o" in v:
            return made[v["$o"]]
        if "$t" in v:
            return tuple(value(x) if type(x) in (list, dict) else x for x in v["$t"])
        if "$py" in v:
            return _PY_TYPES[v["$py"]]
        raise ValueError(f"unknown value {v!r}")

    for obj, (name, values) in zip(made, entries):
        fields = classes[name]
        if len(fields) != len(values):
            raise ValueError(f"{name}: {len(values)} values for {len(fields)} fields")
        obj.__dict__.update(zip(fields, [value(x) if type(x) in (list, dict) else x for x in values]))
    return made[data["root"]]
