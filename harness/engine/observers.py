"""Observers: told about each communication point; they read values, never change them.

Protocol (all methods optional): ``simulation_initialized(ex, tick)``, ``step_complete(ex, tick)``,
``simulation_finished(ex, error)`` -- the last one always runs (also after a failure or Ctrl-C), so a recorder
flushes what it has. ``ex`` is the :class:`eecosim.engine.execution.Execution`; read values with ``ex.get(comp, names)``.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from array import array
from pathlib import Path

from eecosim.engine.errors import NonFiniteValue, OutputError, StepSizeError
from eecosim.engine.time import TICKS_PER_SECOND, seconds


class Observer:
    #: whether the observer must be told about every communication point; one that is not (a progress line) lets
    #: the compiled loop (eecosim.engine.kernel) run and is told at the end of each of its chunks
    every_point = True

    def simulation_initialized(self, ex, tick: int) -> None:
        pass

    def step_complete(self, ex, tick: int) -> None:
        pass

    def simulation_finished(self, ex, error: BaseException | None) -> None:
        pass


class Recorder(Observer):
    """Records ``variables`` ("comp.var") every ``interval`` [s] (None: at every communication point) and at every
    early-return point (an FMU's lastSuccessfulTime, written exactly: ``ex.time_of``).

    Rows are kept in memory and, with ``path``, appended to a CSV file in chunks: the header and the first row at
    once, then every ``flush_rows`` rows or, when a row is recorded ``flush_seconds`` of wall time or more after
    the last write, with that row, and at the end; a run whose process is killed or crashes in native code
    (nothing of Python runs then) loses at most the rows of the chunk it was filling: fewer than ``flush_rows``,
    recorded within ``flush_seconds`` of wall time before the crash. Column names are "comp.var"; the first column is ``time``.
    String outputs are recorded as text, Binary outputs as hex digits (CSV: as they are, unquoted where the csv
    module allows); neither is checked for finiteness.
    A row holding NaN or inf is not recorded: NonFiniteValue names the column (the last finite row is kept).
    A write that fails (disk full) raises OutputError naming the file; the rows written before stay intact.
    ``derived``: (column, recorded column, a, b) of columns computed from a recorded one as ``a * value + b``
    (a system's ``signals`` table in SI units), written after the recorded columns and in :meth:`to_pandas`.
    """

    _readers = None     # [(slave, accessor)] per component, set at simulation_initialized
    _binary: list = []  # row positions of Binary columns (recorded as hex), set there too
    _numeric = None     # row positions of the numbers where some columns are text (None: all are numbers)

    def __init__(self, variables: list[str], interval: float | None = None, path: str | Path | None = None,
                 flush_rows: int = 256, flush_seconds: float = 0.5, *,
                 derived: list[tuple[str, str, float, float]] = ()):
        self.variables = list(variables)
        self.derived = list(derived)
        self.interval = interval
        self.path = Path(path) if path else None
        self.flush_rows, self.flush_seconds = flush_rows, flush_seconds
        self._last_flush = time.monotonic()
        self.rows = Rows()
        self._pending = 0
        self._file = None
        self._writer = None

    def simulation_initialized(self, ex, tick):
        self.groups = {}
        for v in self.variables:
            comp, dot, var = v.partition(".")
            if not dot:
                raise StepSizeError(f"record variable {v!r} must be 'component.variable'")
            self.groups.setdefault(comp, []).append(var)
        self.order = [(c, vs) for c, vs in self.groups.items()]
        self.columns = ["time"] + [f"{c}.{v}" for c, vs in self.order for v in vs]
        self._derived = [(name, self.columns.index(src), a, b) for name, src, a, b in self.derived
                         if name not in self.columns]
        # each component's accessor resolved once (what ex.get looks up per call); ex.get where there are no slaves
        slaves = getattr(ex, "slaves", None)
        self._readers = None
        if isinstance(slaves, dict) and all(c in slaves for c, _ in self.order):
            self._readers = [(slaves[c], slaves[c].accessor(list(vs))) for c, vs in self.order]
        # columns holding text (String) and bytes (Binary, recorded as hex): not numbers, never NaN-checked
        kinds = [None] + [_kind(slaves, c, v) for c, vs in self.order for v in vs]
        self._binary = [i for i, k in enumerate(kinds) if k == "binary"]
        self._numeric = ([i for i, k in enumerate(kinds) if k not in ("string", "binary")]
                         if any(k in ("string", "binary") for k in kinds) else None)
        self.t0 = tick
        self.every = None
        if self.interval is not None:
            self.every = round(self.interval * TICKS_PER_SECOND)
            if self.every <= 0:
                raise StepSizeError(f"record interval must be > 0 s, got {self.interval!r}")
        if self.path:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "w", newline="")
            self._writer = csv.writer(self._file)
            self._writer.writerow(self.columns + [d[0] for d in self._derived])
        self._record(ex, tick)
        self.flush()

    def _record(self, ex, tick):
        time_of = getattr(ex, "time_of", None)
        row = [seconds(tick) if time_of is None else time_of(tick)]
        if self._readers is not None:
            for slave, acc in self._readers:
                row.extend(slave.get(acc))
        else:
            for comp, vs in self.order:
                row.extend(ex.get(comp, vs))
        for i in self._binary:
            row[i] = row[i].hex()
        self._take(ex, row)

    def _take(self, ex, row: list) -> None:
        """Check the row (NaN/inf: NonFiniteValue naming the column, the row not recorded) and keep it."""
        numeric = self._numeric
        x = sum(row) if numeric is None else sum(row[i] for i in numeric)
        if x - x != 0.0:
            for col, v in zip(self.columns, row):
                if not isinstance(v, str) and not math.isfinite(v):
                    comp = col.partition(".")[0]
                    raise NonFiniteValue(f"{col} = {v!r} at t = {row[0]:.9g} s (component {comp!r}, "
                                         f"{getattr(ex.slaves.get(comp), 'source', '?')}); recording stopped at the "
                                         f"last finite row", component=comp, variable=col.partition(".")[2],
                                         time=row[0], value=v)
        self.rows.append(row)
        self._pending += 1
        if self._writer is not None and (self._pending >= self.flush_rows
                                         or time.monotonic() - self._last_flush >= self.flush_seconds):
            self.flush()

    def add_rows(self, rows: list[list[float]]) -> None:
        """Rows made elsewhere (the compiled loop; finite, numbers only, in this recorder's columns), kept and
        flushed as :meth:`_record` does (every ``flush_rows`` rows, so a failing write leaves the same rows)."""
        i = 0
        while i < len(rows):
            take = len(rows) - i if self._writer is None else max(1, min(len(rows) - i,
                                                                           self.flush_rows - self._pending))
            self.rows.extend(rows[i:i + take])
            self._pending += take
            i += take
            if self._writer is not None and (self._pending >= self.flush_rows
                                             or time.monotonic() - self._last_flush >= self.flush_seconds):
                self.flush()

    def add_block(self, flat: array, n: int) -> None:
        """``n`` rows made elsewhere (the compiled loop; finite, numbers only, in this recorder's columns) as one
        flat array of doubles, row after row, kept as they are (:class:`Rows`); with a file, as :meth:`add_rows`."""
        if self._writer is not None:
            c = len(self.columns)
            self.add_rows([flat[j:j + c].tolist() for j in range(0, n * c, c)])
            return
        self.rows.add_block(flat, n, len(self.columns))

    def step_complete(self, ex, tick):
        if self.every is None or (tick - self.t0) % self.every == 0 or (
                getattr(ex, "is_early_point", None) is not None and ex.is_early_point(tick)):
            self._record(ex, tick)

    def final_sample(self, ex, tick):
        """A last row at ``tick`` (an FMU's last successful time when it ended the run), unless there is one."""
        if not self.rows or round(self.rows[-1][0] * TICKS_PER_SECOND) != tick:
            self._record(ex, tick)

    def flush(self):
        if self._writer is not None and self._pending:
            try:
                for row in self.rows[-self._pending:]:
                    self._writer.writerow([x if isinstance(x, str) else repr(x) for x in self._with_derived(row)])
                self._file.flush()
                self._last_flush = time.monotonic()
            except OSError as exc:
                kept = len(self.rows) - self._pending
                self._pending = 0
                raise OutputError(f"cannot write {self.path}: {exc.strerror or exc} (errno {exc.errno}); the first "
                                  f"{kept} rows were written before and are intact") from None
        self._pending = 0

    def simulation_finished(self, ex, error):
        try:
            self.flush()
        finally:
            if self._file is not None:
                try:
                    self._file.close()
                except OSError:
                    pass
                self._file = None

    def _with_derived(self, row: list) -> list:
        if not self._derived:
            return row
        return row + [row[i] if (a, b) == (1.0, 0.0) else a * row[i] + b for _, i, a, b in self._derived]

    def table(self) -> "Table":
        """The recorded rows as a :class:`Table` (columns on demand, pandas not imported)."""
        return Table(self.columns, self.rows, getattr(self, "_derived", ()))

    def to_pandas(self):
        return self.table().to_pandas()


class Rows:
    """A recorder's rows in order, a sequence of rows (lists): the rows the Python loop records, each a list, and
    the blocks of rows the compiled loop hands over, each kept as the flat array of doubles it wrote (row after
    row), made into lists only where a row is asked for. :meth:`column` and :meth:`matrix` read the blocks as they
    are, without a Python float per value (the same doubles, bit for bit)."""

    def __init__(self, rows=()):
        self._parts: list = []     # lists of rows, and (flat array('d'), n rows, n columns) blocks
        self._n = 0
        self.extend(rows)

    def append(self, row) -> None:
        if not self._parts or not isinstance(self._parts[-1], list):
            self._parts.append([])
        self._parts[-1].append(row)
        self._n += 1

    def extend(self, rows) -> None:
        for row in rows:
            self.append(row)

    def add_block(self, flat: array, n: int, n_cols: int) -> None:
        if len(flat) != n * n_cols:
            raise ValueError(f"a block of {n} rows x {n_cols} columns needs {n * n_cols} values, got {len(flat)}")
        if n:
            self._parts.append((flat, n, n_cols))
            self._n += n

    def __len__(self) -> int:
        return self._n

    def __bool__(self) -> bool:
        return self._n > 0

    def _row(self, part, j: int) -> list:
        if isinstance(part, list):
            return part[j]
        flat, _, c = part
        return flat[j * c:(j + 1) * c].tolist()

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError("row index out of range")
        for part in self._parts:
            n = len(part) if isinstance(part, list) else part[1]
            if i < n:
                return self._row(part, i)
            i -= n
        raise IndexError("row index out of range")  # pragma: no cover

    def __iter__(self):
        for part in self._parts:
            if isinstance(part, list):
                yield from part
            else:
                flat, n, c = part
                for j in range(n):
                    yield flat[j * c:(j + 1) * c].tolist()

    def __eq__(self, other) -> bool:
        try:
            return len(self) == len(other) and all(a == b for a, b in zip(self, other))
        except TypeError:
            return NotImplemented

    def blocks(self) -> bool:
        """Whether some rows are kept as blocks of doubles."""
        return any(not isinstance(p, list) for p in self._parts)

    def column(self, i: int):
        """Column ``i`` as a NumPy array (what ``np.array([r[i] for r in rows])`` gives)."""
        import numpy as np

        if not self.blocks():
            return np.array([r[i] for r in self])
        pieces = [np.array([r[i] for r in p]) if isinstance(p, list) else
                  np.frombuffer(p[0], dtype=np.float64).reshape(p[1], p[2])[:, i] for p in self._parts]
        if any(x.dtype != np.float64 for x in pieces):     # a list part of other types: as without blocks
            return np.array([r[i] for r in self])
        return np.concatenate(pieces) if pieces else np.array([])

    def column_floats(self, i: int) -> list[float]:
        """Column ``i`` as Python floats (``np.asarray(self.column(i), dtype=float).tolist()``), without NumPy."""
        out: list[float] = []
        for p in self._parts:
            if isinstance(p, list):
                out += [float(r[i]) for r in p]
            else:
                flat, _, c = p
                out += flat[i::c].tolist()
        return out

    def matrix(self):
        """All rows as one 2-D float64 NumPy array, or None where a row holds anything but floats."""
        import numpy as np

        pieces = []
        for p in self._parts:
            if isinstance(p, list):
                if not all(type(v) is float for r in p for v in r):
                    return None
                pieces.append(np.array(p, dtype=np.float64).reshape(len(p), -1))
            else:
                pieces.append(np.frombuffer(p[0], dtype=np.float64).reshape(p[1], p[2]))
        return np.concatenate(pieces) if pieces else None


class Table:
    """Recorded rows by column name without pandas: a read-only mapping of column name to a NumPy array (made on
    first use; the values a DataFrame column of the same rows holds, bit for bit), with the ``derived`` columns
    (name, source column's position, a, b: ``a * value + b``) after the recorded ones; :meth:`floats` gives a
    column as Python floats without NumPy (what a run's metrics read); :meth:`to_pandas` makes the DataFrame
    (:attr:`eecosim.engine.run.CosimResult.frame`)."""

    def __init__(self, columns: list[str], rows: list[list], derived=()):
        self.recorded = list(columns)
        self.rows = rows
        self.derived = list(derived)
        self.columns = self.recorded + [d[0] for d in self.derived]
        self._where = {c: i for i, c in enumerate(self.recorded)}
        self._derived = {d[0]: d[1:] for d in self.derived}
        self._cache: dict = {}

    def __len__(self) -> int:
        return len(self.rows)

    def __contains__(self, name) -> bool:
        return name in self._where or name in self._derived

    def __iter__(self):
        return iter(self.columns)

    def __getitem__(self, name: str):
        if name in self._cache:
            return self._cache[name]
        import numpy as np

        if name in self._where:
            i = self._where[name]
            col = self.rows.column(i) if isinstance(self.rows, Rows) else np.array([r[i] for r in self.rows])
        elif name in self._derived:
            i, a, b = self._derived[name]
            col = self[self.recorded[i]]
            col = col if (a, b) == (1.0, 0.0) else a * col + b
        else:
            raise KeyError(name)
        self._cache[name] = col
        return col

    def floats(self, name: str) -> list[float]:
        """Column ``name`` as Python floats, what ``np.asarray(self[name], dtype=float).tolist()`` gives, without
        NumPy (what the metrics read: eecosim.paper.metrics)."""
        if name in self._where:
            i = self._where[name]
            if isinstance(self.rows, Rows):
                return self.rows.column_floats(i)
            return [float(r[i]) for r in self.rows]
        if name in self._derived:
            i, a, b = self._derived[name]
            col = self.floats(self.recorded[i])
            return col if (a, b) == (1.0, 0.0) else [a * v + b for v in col]
        raise KeyError(name)

    def renamed(self, names: dict[str, str]) -> "Table":
        """The same rows with columns renamed (``names``: old -> new; the others kept)."""
        t = Table([names.get(c, c) for c in self.recorded], self.rows,
                  [(names.get(d[0], d[0]), *d[1:]) for d in self.derived])
        t._cache = {names.get(k, k): v for k, v in self._cache.items()}
        return t

    def to_pandas(self):
        import pandas as pd

        m = self.rows.matrix() if isinstance(self.rows, Rows) and self.rows.blocks() else None
        if m is not None and m.shape[1] == len(self.recorded):   # the compiled loop's blocks: the same frame
            df = pd.DataFrame(m, columns=self.recorded)
        else:
            df = pd.DataFrame(list(self.rows), columns=self.recorded)
        for name, i, a, b in self.derived:
            col = df[self.recorded[i]]
            df[name] = col if (a, b) == (1.0, 0.0) else a * col + b
        return df


def _kind(slaves, comp: str, var: str) -> str | None:
    """The kind of ``comp.var`` ('real', 'string', ...), None where it cannot be told."""
    try:
        return slaves[comp].variables[var].kind
    except (KeyError, TypeError, AttributeError):
        return None


class NonFiniteWatchdog(Observer):
    """Raises NonFiniteValue naming component, variable and time as soon as a watched value is NaN or infinite.

    ``variables``: "comp.var" list; None = every value the master moves between components.
    """

    def __init__(self, variables: list[str] | None = None):
        self.variables = variables

    def simulation_initialized(self, ex, tick):
        if self.variables is None:
            self.refs = [(c, v) for c, vs in ex.moved_values().items() for v in vs]
        else:
            self.refs = [tuple(v.split(".", 1)) for v in self.variables]
        self.step_complete(ex, tick)

    def step_complete(self, ex, tick):
        for comp, var in self.refs:
            x = ex.value(comp, var)
            if x is not None and not isinstance(x, (str, bytes)) and not math.isfinite(x):
                raise NonFiniteValue(f"{comp}.{var} = {x!r} at t = {seconds(tick):.9g} s "
                                     f"(component {comp!r}, {ex.slaves[comp].source})")


class Progress(Observer):
    """Prints the simulated time and the wall time to ``stream`` about every ``every_s`` seconds of wall time, one
    plain line each (a terminal or not), after ``label`` (what runs: the system's name)."""

    every_point = False

    def __init__(self, stop_tick: int, stream=sys.stderr, every_s: float = 2.0, label: str = ""):
        self.stop, self.stream, self.every = stop_tick, stream, every_s
        self.label = f"{label}: " if label else "  "

    def simulation_initialized(self, ex, tick):
        self.t0 = self.last = time.perf_counter()
        self.start = tick

    def step_complete(self, ex, tick):
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            frac = (tick - self.start) / max(1, self.stop - self.start)
            print(f"{self.label}t = {seconds(tick):.4f} s ({100 * frac:.0f}%), wall {now - self.t0:.1f} s",
                  file=self.stream, flush=True)
