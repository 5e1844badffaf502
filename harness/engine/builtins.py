"""``builtin:NAME`` FMUs: names a project resolves to FMU files, so system files need no paths.

A resolver is a callable ``resolver() -> {name: path}`` that builds or finds its FMUs (it may build them the first
time it is called), or its ``"module:function"`` name, imported when a system first needs it. Resolvers come from
two places, looked up in this order:

* :func:`register` (a program, a study package or a test that registers its own);
* the ``eecosim.builtin_fmus`` entry point group of installed packages (``pyproject.toml``)::

      [project.entry-points."eecosim.builtin_fmus"]
      myproject = "myproject.fmus:built_fmus"

The engine knows no FMU of its own: eecosim's FMUs are registered by the project's entry point like any other.
"""

from __future__ import annotations

import importlib
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Mapping

from eecosim.engine.errors import SystemFileError

def __getattr__(name: str):
    # importlib.metadata (~20 ms to import) only when the entry points are read: a registered name needs none
    if name == "metadata":
        from importlib import metadata

        return metadata
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


PREFIX = "builtin:"
ENTRY_POINT_GROUP = "eecosim.builtin_fmus"

Resolver = Callable[[], Mapping[str, "str | Path"]]


class Registry:
    """Resolvers by name, in registration order; entry points are read once, on first use."""

    def __init__(self, group: str = ENTRY_POINT_GROUP):
        self.group = group
        self._resolvers: dict[str, Resolver] = {}
        self._entry_points_read = False
        self._lock = threading.Lock()
        self._local = threading.local()    # .memo: the answers of :meth:`once`'s block (this thread's)

    @contextmanager
    def once(self):
        """Within the block each resolver is asked once in this thread and its answer reused: the components of
        one run resolved together (a resolver that checks its build -- eecosim's: a stat of its sources -- does it
        once per run, not once per component)."""
        if getattr(self._local, "memo", None) is not None:
            yield
            return
        self._local.memo = {}
        try:
            yield
        finally:
            self._local.memo = None

    def _ask(self, resolver: Resolver):
        memo = getattr(self._local, "memo", None)
        if memo is None:
            return resolver()
        if id(resolver) not in memo:
            memo[id(resolver)] = (resolver, resolver())   # the resolver kept: its id stays its own
        return memo[id(resolver)][1]

    def register(self, name: str, resolver: "Resolver | str") -> None:
        """Add (or replace) the resolver ``name``: a callable or its ``"module:function"`` name."""
        if isinstance(resolver, str):
            resolver = _Lazy(name, resolver)
        if not callable(resolver):
            raise TypeError(f"builtin FMU resolver {name!r} must be callable, got {resolver!r}")
        with self._lock:
            self._resolvers[name] = resolver

    def unregister(self, name: str) -> None:
        with self._lock:
            self._resolvers.pop(name, None)

    def _read_entry_points(self) -> None:
        with self._lock:
            if self._entry_points_read:
                return
            self._entry_points_read = True
            from importlib import metadata

            for ep in metadata.entry_points(group=self.group):
                self._resolvers.setdefault(ep.name, _Lazy(ep.name, ep.value))

    def resolvers(self) -> dict[str, Resolver]:
        self._read_entry_points()
        with self._lock:
            return dict(self._resolvers)

    def _in_order(self):
        """The registered resolvers, then (read when the loop gets there) the entry points' others."""
        with self._lock:
            registered = dict(self._resolvers)
        yield from registered.values()
        for name, resolver in self.resolvers().items():
            if registered.get(name) is not resolver:
                yield resolver

    def resolve(self, key: str) -> Path:
        """The FMU file named ``builtin:key``; SystemFileError listing the known names when none has it. The
        registered resolvers are asked first; the entry points are read (a scan of every installed package's
        metadata) only when none of them has ``key``."""
        known: list[str] = []
        for resolver in self._in_order():
            fmus = self._ask(resolver)
            if key in fmus:
                return Path(fmus[key])
            known += list(fmus)
        if not known:
            raise SystemFileError(f"no built-in FMU {key!r}: no builtin FMU resolver is registered (entry point "
                                  f"group {self.group!r})")
        raise SystemFileError(f"no built-in FMU {key!r} (built-in: {', '.join(sorted(set(known)))})")


class _Lazy:
    """A resolver named ``"module:function"``, imported when first called (a project's FMU builder is imported
    only when a system names one of its FMUs)."""

    def __init__(self, name: str, spec: str):
        self.name, self.spec = name, spec
        self._fn: Resolver | None = None

    def __call__(self):
        if self._fn is None:
            module, _, attr = self.spec.partition(":")
            try:
                fn = importlib.import_module(module)
                for part in attr.split("."):
                    fn = getattr(fn, part)
            except Exception as exc:
                raise SystemFileError(f"builtin FMU resolver {self.name!r} ({self.spec}) cannot be loaded: "
                                      f"{type(exc).__name__}: {exc}") from None
            self._fn = fn
        return self._fn()


REGISTRY = Registry()
register = REGISTRY.register
unregister = REGISTRY.unregister
resolve = REGISTRY.resolve
once = REGISTRY.once
