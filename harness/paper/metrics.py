"""Metrics of one collision run, read from any time series (reference solver or co-simulation).

Input: a pandas DataFrame (or mapping of equal-length arrays) with a time column ``t`` [s] and, by name, the
signals of the FMU contract (fmus/README.md): ``F_contact``, ``F_robot`` [N], ``v_t`` [m/s], ``a_t`` [m/s^2],
``x`` (slider coordinate, bi-stable only) [m], ``v_c`` [m/s], and optionally ``delta`` (penetration into the
obstacle) [m], ``sensor``/``braking`` flags and the event-time signals ``t_sensor``, ``t_detect``, ``t_react``
[s] (-1 before the event). Event-time signals, where present, are preferred over flags because they are located
inside a step rather than at the next sample. Likewise the end-effector FMUs' per-step extremes
(``F_contact_max``, ``F_robot_max``, ``F_robot_min``, ``v_t_min``, ``a_t_min``, ``a_t_max``), their onset counter
``n_onsets`` and first-event times ``t_contact``, ``t_backstop``, and the robot's ``t_standstill`` are used where
present: with them the metrics of a co-simulation do not depend on its communication step.

Output keys (SI units; times relative to the contact onset except ``t_contact``):
peak_contact_force, peak_robot_force, t_contact, t_detect, t_react, n_onsets, mode, t_backstop, v_t_min,
a_t_min_g, a_t_max_g, stroke_exceeded, delta_max (deepest penetration at the recorded points [m]).

A metric the series lacks a signal for (a foreign robot whose system file does not map it in a component's
``signals`` table) is None, and ``incomplete`` (present only then) maps its key to a hint naming the ``signals``
entry to add: ``mode`` needs ``v_c`` (or ``t_standstill``) when the slider reached the back end-stop after the
reaction, ``v_t_min`` needs ``v_t`` (rigid: ``v_r``), ``peak_robot_force`` needs ``F_robot``. Without ``t`` or
``F_contact`` nothing can be computed: :class:`MetricsError`, with the same kind of hint.

Bounces (``n_onsets``) are the rising edges of the contact force: after a slow re-contact the hysteresis term
of eq 3 can cancel the elastic one while the tool is still inside the obstacle's deformation, so the tool leaves
the surface (F_contact = 0) before the penetration delta is back to zero -- the force profile of Fig. 5b counts
those as bounces too.

Working modes (section 4.2): 1 -- the slider never reaches the back end-stop; 2 -- it reaches it after the robot
stands still (commanded velocity back to zero after braking); 3 -- before. ``mode`` is None for the rigid
end-effector (no slider).

One algorithm, two formulations: with NumPy (any input: a DataFrame, a mapping of arrays, a run's
:class:`eecosim.engine.observers.Table`) where the process has imported NumPy, and on Python floats for a run's
Table where it has not (issue 25: ``eecosim run`` does not import NumPy, ~0.1-0.2 s of its process; the Table
hands over its recorded doubles as they are, :meth:`~eecosim.engine.observers.Table.floats`). NumPy is the faster
of the two on long series (1.2 against 65 ms on the reference solver's 74k samples of fig5; 0.4 against 1.7 ms on
a 1451-row run), hence used wherever it is loaded anyway. They give the same values bit for bit
(tests/harness/test_metrics_python.py: the paper's runs, the reference solver's series, series with NaN,
infinities, overflowing sums, empty and missing columns; errors of the same type and message): comparisons and
the interpolation are the same IEEE operations, a maximum or minimum is NaN where a value is NaN as NumPy's; only
the sign of an extreme that is zero may differ where a column holds both 0.0 and -0.0 (NumPy's reduction picks
either, Python's ``max`` the first).
"""

from __future__ import annotations

import math
import sys
from typing import Mapping

G = 9.80665  # m/s^2, standard gravity (accelerations in g)

METRIC_KEYS = ("peak_contact_force", "peak_robot_force", "t_contact", "t_detect", "t_react", "n_onsets", "mode",
               "t_backstop", "v_t_min", "a_t_min_g", "a_t_max_g", "stroke_exceeded", "delta_max")

UNITS = {"peak_contact_force": "N", "peak_robot_force": "N", "t_contact": "s", "t_detect": "s", "t_react": "s",
         "n_onsets": "", "mode": "", "t_backstop": "s", "v_t_min": "m/s", "a_t_min_g": "g", "a_t_max_g": "g",
         "stroke_exceeded": "", "delta_max": "m"}


class MetricsError(ValueError):
    """The time series lacks a signal the metrics need, or holds a non-finite value."""


def signal_hint(name: str) -> str:
    """How a system file provides the signal ``name`` a metric needs."""
    return f'add {name} = "<variable>" to the signals table of the component that has it'


def _col(ts, name: str, required: bool = True) -> list[float] | None:
    """Column ``name`` as a list of Python floats (None, or MetricsError if ``required``, where it is absent)."""
    if name in ts:
        if isinstance(ts, _table_class()):
            return ts.floats(name)      # the run's recorded doubles, NumPy not imported
        import numpy as np

        return np.asarray(ts[name], dtype=float).tolist()
    if required:
        raise MetricsError(f"time series has no column {name!r} (columns: {', '.join(map(str, ts))}); "
                           f"{signal_hint(name)}")
    return None


def _table_class():
    from eecosim.engine.observers import Table

    return Table


def _max(a: list[float]) -> float:
    """NumPy's ``max`` of ``a``: NaN where a value is NaN; ValueError for an empty list."""
    if not a:
        raise ValueError("zero-size array to reduction operation maximum which has no identity")
    s = sum(a)
    if s != s and any(v != v for v in a):    # a NaN makes the sum NaN (as do inf and -inf: then look)
        return math.nan
    return max(a)


def _min(a: list[float]) -> float:
    """NumPy's ``min`` of ``a`` (see :func:`_max`)."""
    if not a:
        raise ValueError("zero-size array to reduction operation minimum which has no identity")
    s = sum(a)
    if s != s and any(v != v for v in a):
        return math.nan
    return min(a)


def _first_crossing(t: list[float], s: list[float]) -> float | None:
    """Time the signal ``s`` first goes from <= 0 to > 0, linearly interpolated between samples."""
    i = next((j for j, v in enumerate(s) if v > 0), None)
    if i is None:
        return None
    if i == 0:
        return float(t[0])
    s0, s1 = s[i - 1], s[i]
    return float(t[i - 1] + (t[i] - t[i - 1]) * (-s0) / (s1 - s0)) if s1 != s0 else float(t[i])


def _event_time(t, ts, time_col: str, flag_col: str) -> float | None:
    ev = _col(ts, time_col, required=False)
    if ev is not None:
        last = next((v for v in reversed(ev) if v >= 0), None)
        if last is not None:
            return float(last)
    flag = _col(ts, flag_col, required=False)
    if flag is not None:
        i = next((j for j, v in enumerate(flag) if v > 0.5), None)
        if i is not None:
            return float(t[i])
    return None


#: every column :func:`compute_metrics` reads (besides the time), by bare name: what a study records
#: (eecosim.engine.run.run_system's ``signals``); tests/harness/test_record_needed.py holds it complete
SIGNALS = ("F_contact", "F_robot", "delta", "t_contact", "n_onsets", "t_sensor", "sensor", "t_react", "braking", "x",
           "t_backstop", "t_standstill", "v_c", "v_t", "v_r", "a_t", "F_contact_max", "F_robot_max", "F_robot_min",
           "v_t_min", "a_t_min", "a_t_max")


def compute_metrics(ts: Mapping, C2: float | None = None) -> dict:
    """Metrics of a collision run (see module docstring). ``C2`` [m]: back end-stop distance (bi-stable only)."""
    if "numpy" in sys.modules or not isinstance(ts, _table_class()):
        return _numpy_metrics(ts, C2)
    return _python_metrics(ts, C2)


def _python_metrics(ts: Mapping, C2: float | None = None) -> dict:
    """:func:`compute_metrics` on Python floats."""
    incomplete: dict[str, str] = {}
    t = _col(ts, "t")
    F_c = _col(ts, "F_contact")
    F_r = _col(ts, "F_robot", required=False)
    for name, a in (("t", t), ("F_contact", F_c), ("F_robot", F_r)):
        if a is None or math.isfinite(sum(a)):     # a NaN or an infinity makes the sum not finite
            continue
        bad = next((i for i, v in enumerate(a) if not math.isfinite(v)), None)
        if bad is not None:
            raise MetricsError(f"column {name!r} is not finite at t = {float(t[bad]):.9g} s (row {bad})")
    delta = _col(ts, "delta", required=False)
    touching = [v > 0 for v in delta] if delta is not None else [v > 0 for v in F_c]
    pushing = [v > 0 for v in F_c]
    onsets = sum(1 for i in range(1, len(pushing)) if pushing[i] and not pushing[i - 1])
    if not pushing:
        raise IndexError("index 0 is out of bounds for axis 0 with size 0")
    n_onsets = int(onsets + (1 if pushing[0] else 0))
    t_contact = _first_crossing(t, delta if delta is not None else F_c)
    ev = _event_time(t, ts, "t_contact", "__none__")
    if ev is not None:
        t_contact = ev
    n_col = _col(ts, "n_onsets", required=False)
    if n_col is not None:
        n_onsets = int(round(n_col[-1]))
    t_sensor = _event_time(t, ts, "t_sensor", "sensor")
    t_react = _event_time(t, ts, "t_react", "braking")

    x = _col(ts, "x", required=False)
    bistable = x is not None and any(math.isfinite(v) for v in x)
    mode = t_backstop = stroke = None
    if bistable:
        if C2 is None:
            raise MetricsError("metrics of a bi-stable run need the back end-stop distance C2")
        back = [v < -C2 for v in x]
        t_backstop = _first_crossing(t, [-C2 - v for v in x]) if any(back) else None
        ev = _event_time(t, ts, "t_backstop", "__none__")
        if ev is not None:
            t_backstop = ev
        stroke = any(b and c for b, c in zip(back, touching))
        mode = _mode(t_backstop, t_react, lambda: _event_time(t, ts, "t_standstill", "__none__"),
                     lambda: _col(ts, "v_c", required=False), lambda v_c: _standstill_time(t, v_c, t_react),
                     incomplete)
    v_t = _col(ts, "v_t", required=False)
    if v_t is None:  # rigid end-effector: the tool is the flange
        v_t = _col(ts, "v_r", required=False)
    a_t = _col(ts, "a_t", required=False)
    if a_t is None:
        a_t = [math.nan]
    peak_c = max(_max(F_c), _extreme(ts, "F_contact_max", _max))
    if F_r is None and _col(ts, "F_robot_max", required=False) is None:
        peak_r = None
        incomplete["peak_robot_force"] = "needs the force on the robot F_robot: " + signal_hint("F_robot")
    else:
        peak_r = max(0.0 if F_r is None else _max([abs(v) for v in F_r]), abs(_extreme(ts, "F_robot_max", _max)),
                     abs(_extreme(ts, "F_robot_min", _min)))
    v_t_min = min(math.inf if v_t is None else _min(v_t), _extreme(ts, "v_t_min", _min))
    if v_t is None and not math.isfinite(v_t_min):
        v_t_min = None
        incomplete["v_t_min"] = ("needs the tool velocity v_t (rigid end-effector: the flange velocity v_r): "
                                 + signal_hint("v_t") + " (or v_r)")
    return _record(peak_c, peak_r, t_contact, t_sensor, t_react, n_onsets, mode, t_backstop, v_t_min,
                   min(_min(a_t), _extreme(ts, "a_t_min", _min)), max(_max(a_t), _extreme(ts, "a_t_max", _max)),
                   stroke, _max(delta) if delta is not None and delta else None, incomplete)


def _mode(t_backstop, t_react, standstill_event, commanded, standstill_of, incomplete) -> int | None:
    """The working mode of a bi-stable run (1: never on the back end-stop; 2: on it after the robot stood still; 3:
    before), both formulations: ``standstill_event()`` the recorded standstill time, ``commanded()`` the v_c column,
    ``standstill_of(v_c)`` the standstill time from it; None (and why, in ``incomplete``) where neither is there."""
    if t_backstop is None:
        return 1
    t_still = standstill_event()
    v_c = commanded()
    if t_still is None and t_react is not None and v_c is None:
        # braked before the back end-stop or after: only the standstill time tells
        incomplete["mode"] = ("needs the commanded velocity v_c (or the standstill time t_standstill) to "
                              "tell mode 2 from 3: " + signal_hint("v_c") + " (or t_standstill)")
        return None
    if t_still is None:
        t_still = standstill_of(v_c)
    return 2 if (t_still is not None and t_backstop >= t_still) else 3


def _record(peak_c, peak_r, t_contact, t_sensor, t_react, n_onsets, mode, t_backstop, v_t_min, a_t_min, a_t_max,
            stroke, delta_max, incomplete) -> dict:
    """The metrics record of both formulations from the quantities they computed (accelerations in m/s^2)."""
    def finite(v):
        return v if math.isfinite(v) else None

    def rel(v):
        return None if v is None or t_contact is None else v - t_contact

    touched = t_contact is not None or n_onsets > 0 or peak_c > 0
    if not touched:   # a run that ends before the collision: no working mode, no penetration to report
        mode = stroke = None
    out = {
        "peak_contact_force": peak_c,
        "peak_robot_force": peak_r,
        "t_contact": t_contact,
        "t_detect": rel(t_sensor),
        "t_react": rel(t_react),
        "n_onsets": n_onsets,
        "mode": mode,
        "t_backstop": rel(t_backstop),
        "v_t_min": v_t_min,
        "a_t_min_g": finite(a_t_min / G),
        "a_t_max_g": finite(a_t_max / G),
        "stroke_exceeded": stroke,
        # deepest penetration of the obstacle at the recorded points [m] (None without a delta signal)
        "delta_max": delta_max if touched else None,
    }
    if not touched:
        out["note"] = NO_CONTACT
    if incomplete:
        out["incomplete"] = incomplete
    return out


NO_CONTACT = "no contact happened in the run: no working mode, no penetration"


def _extreme(ts, name: str, fn) -> float:
    """fn (:func:`_max` or :func:`_min`) of an optional per-step extreme column; 0 when absent (|peaks| are >= 0
    anyway)."""
    a = _col(ts, name, required=False)
    if not a:
        return math.nan if name in ("v_t_min", "a_t_min", "a_t_max") else 0.0
    return fn(a)


def _standstill_time(t: list[float], v_c: list[float], t_react: float | None) -> float | None:
    """First time after the reaction at which the commanded velocity is back to zero [s]."""
    if t_react is None:
        return None
    i = next((j for j, (tj, v) in enumerate(zip(t, v_c)) if tj > t_react and abs(v) <= 1e-12), None)
    return float(t[i]) if i is not None else None


# ---------------------------------------------------------------- the NumPy formulation
def _col_np(ts, name: str, required: bool = True):
    import numpy as np

    if name in ts:
        a = np.asarray(ts[name], dtype=float)
        return a
    if required:
        raise MetricsError(f"time series has no column {name!r} (columns: {', '.join(map(str, ts))}); "
                           f"{signal_hint(name)}")
    return None


def _first_crossing_np(t, s) -> float | None:
    """:func:`_first_crossing` of NumPy arrays."""
    import numpy as np

    pos = s > 0
    idx = np.flatnonzero(pos)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    s0, s1 = s[i - 1], s[i]
    return float(t[i - 1] + (t[i] - t[i - 1]) * (-s0) / (s1 - s0)) if s1 != s0 else float(t[i])


def _event_time_np(t, ts, time_col: str, flag_col: str) -> float | None:
    import numpy as np

    ev = _col_np(ts, time_col, required=False)
    if ev is not None:
        valid = ev[ev >= 0]
        if valid.size:
            return float(valid[-1])
    flag = _col_np(ts, flag_col, required=False)
    if flag is not None:
        idx = np.flatnonzero(flag > 0.5)
        if idx.size:
            return float(t[idx[0]])
    return None


def _numpy_metrics(ts: Mapping, C2: float | None = None) -> dict:
    """:func:`compute_metrics` with NumPy (the formulation this module had first)."""
    import numpy as np

    incomplete: dict[str, str] = {}
    t = _col_np(ts, "t")
    F_c = _col_np(ts, "F_contact")
    F_r = _col_np(ts, "F_robot", required=False)
    for name, a in (("t", t), ("F_contact", F_c), ("F_robot", F_r)):
        if a is None:
            continue
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise MetricsError(f"column {name!r} is not finite at t = {float(t[bad[0]]):.9g} s (row {int(bad[0])})")
    delta = _col_np(ts, "delta", required=False)
    touching = delta > 0 if delta is not None else F_c > 0
    pushing = F_c > 0
    onsets = np.flatnonzero(pushing[1:] & ~pushing[:-1]) + 1
    n_onsets = int(onsets.size + (1 if pushing[0] else 0))
    t_contact = _first_crossing_np(t, delta if delta is not None else F_c)
    ev = _event_time_np(t, ts, "t_contact", "__none__")
    if ev is not None:
        t_contact = ev
    n_col = _col_np(ts, "n_onsets", required=False)
    if n_col is not None:
        n_onsets = int(round(n_col[-1]))
    t_sensor = _event_time_np(t, ts, "t_sensor", "sensor")
    t_react = _event_time_np(t, ts, "t_react", "braking")

    x = _col_np(ts, "x", required=False)
    bistable = x is not None and np.isfinite(x).any()
    mode = t_backstop = stroke = None
    if bistable:
        if C2 is None:
            raise MetricsError("metrics of a bi-stable run need the back end-stop distance C2")
        back = x < -C2
        t_backstop = _first_crossing_np(t, -C2 - x) if back.any() else None
        ev = _event_time_np(t, ts, "t_backstop", "__none__")
        if ev is not None:
            t_backstop = ev
        stroke = bool(np.any(back & touching))
        mode = _mode(t_backstop, t_react, lambda: _event_time_np(t, ts, "t_standstill", "__none__"),
                     lambda: _col_np(ts, "v_c", required=False), lambda v_c: _standstill_time_np(t, v_c, t_react),
                     incomplete)
    v_t = _col_np(ts, "v_t", required=False)
    if v_t is None:  # rigid end-effector: the tool is the flange
        v_t = _col_np(ts, "v_r", required=False)
    a_t = _col_np(ts, "a_t", required=False)
    if a_t is None:
        a_t = np.array([math.nan])
    peak_c = max(float(np.max(F_c)), _extreme_np(ts, "F_contact_max", np.max))
    if F_r is None and _col_np(ts, "F_robot_max", required=False) is None:
        peak_r = None
        incomplete["peak_robot_force"] = "needs the force on the robot F_robot: " + signal_hint("F_robot")
    else:
        peak_r = max(0.0 if F_r is None else float(np.max(np.abs(F_r))), abs(_extreme_np(ts, "F_robot_max", np.max)),
                     abs(_extreme_np(ts, "F_robot_min", np.min)))
    v_t_min = min(math.inf if v_t is None else float(np.min(v_t)), _extreme_np(ts, "v_t_min", np.min))
    if v_t is None and not math.isfinite(v_t_min):
        v_t_min = None
        incomplete["v_t_min"] = ("needs the tool velocity v_t (rigid end-effector: the flange velocity v_r): "
                                 + signal_hint("v_t") + " (or v_r)")
    return _record(peak_c, peak_r, t_contact, t_sensor, t_react, n_onsets, mode, t_backstop, v_t_min,
                   min(float(np.min(a_t)), _extreme_np(ts, "a_t_min", np.min)),
                   max(float(np.max(a_t)), _extreme_np(ts, "a_t_max", np.max)),
                   stroke, float(np.max(delta)) if delta is not None and delta.size else None, incomplete)


def _extreme_np(ts, name: str, fn) -> float:
    """:func:`_extreme` of NumPy arrays (``fn``: np.max or np.min)."""
    a = _col_np(ts, name, required=False)
    if a is None or a.size == 0:
        return math.nan if name in ("v_t_min", "a_t_min", "a_t_max") else 0.0
    return float(fn(a))


def _standstill_time_np(t, v_c, t_react: float | None) -> float | None:
    """:func:`_standstill_time` of NumPy arrays."""
    import numpy as np

    if t_react is None:
        return None
    idx = np.flatnonzero((t > t_react) & (np.abs(v_c) <= 1e-12))
    return float(t[idx[0]]) if idx.size else None


def format_table(metrics: dict) -> str:
    """The metrics as an aligned two-column text table with units (times in ms where relative)."""
    rows = []
    for k in METRIC_KEYS:
        v = metrics.get(k)
        u = UNITS[k]
        if isinstance(v, float) and u == "s" and k != "t_contact":
            v, u = v * 1e3, "ms"
        if isinstance(v, float):
            txt = f"{v:.6g}"
        else:
            txt = "-" if v is None else str(v)
        rows.append((k, txt, u))
    w = max(len(r[0]) for r in rows)
    table = "\n".join(f"{k:<{w}}  {v:>12} {u}".rstrip() for k, v, u in rows)
    table += "".join(f"\nnot computed: {k}: {why}" for k, why in (metrics.get("incomplete") or {}).items())
    return table + (f"\nnote: {metrics['note']}" if metrics.get("note") else "")


def relative_error(a: float, b: float) -> float:
    """|a - b| / |b| (inf when b = 0 and a != b)."""
    if b == 0:
        return 0.0 if a == 0 else math.inf
    return abs(a - b) / abs(b)
