"""The collision metrics without NumPy (issue 25) give the values of their NumPy formulation bit for bit: the
previous eecosim.paper.metrics (below, as it was, ``numpy_metrics``) and the present one on the paper's
co-simulation runs (a run's Table and its DataFrame), the reference solver's series, and synthetic series with
NaN, infinities, missing and empty columns; errors have the same type and message."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Mapping

import numpy as np
import pandas as pd
import pytest

from eecosim.paper.metrics import G, NO_CONTACT, MetricsError, compute_metrics, signal_hint
from eecosim.paper.collision import run_collision
from eecosim.paper.systems import find_system


# ---------------------------------------------------------------- the NumPy formulation (metrics.py before)
def _col(ts, name: str, required: bool = True):
    if name in ts:
        a = np.asarray(ts[name], dtype=float)
        return a
    if required:
        raise MetricsError(f"time series has no column {name!r} (columns: {', '.join(map(str, ts))}); "
                           f"{signal_hint(name)}")
    return None


def _first_crossing(t: np.ndarray, s: np.ndarray) -> float | None:
    """Time the signal ``s`` first goes from <= 0 to > 0, linearly interpolated between samples."""
    pos = s > 0
    idx = np.flatnonzero(pos)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    s0, s1 = s[i - 1], s[i]
    return float(t[i - 1] + (t[i] - t[i - 1]) * (-s0) / (s1 - s0)) if s1 != s0 else float(t[i])


def _event_time(t, ts, time_col: str, flag_col: str) -> float | None:
    ev = _col(ts, time_col, required=False)
    if ev is not None:
        valid = ev[ev >= 0]
        if valid.size:
            return float(valid[-1])
    flag = _col(ts, flag_col, required=False)
    if flag is not None:
        idx = np.flatnonzero(flag > 0.5)
        if idx.size:
            return float(t[idx[0]])
    return None


def numpy_metrics(ts: Mapping, C2: float | None = None) -> dict:
    """Metrics of a collision run (see module docstring). ``C2`` [m]: back end-stop distance (bi-stable only)."""
    incomplete: dict[str, str] = {}
    t = _col(ts, "t")
    F_c = _col(ts, "F_contact")
    F_r = _col(ts, "F_robot", required=False)
    for name, a in (("t", t), ("F_contact", F_c), ("F_robot", F_r)):
        if a is None:
            continue
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise MetricsError(f"column {name!r} is not finite at t = {float(t[bad[0]]):.9g} s (row {int(bad[0])})")
    delta = _col(ts, "delta", required=False)
    touching = delta > 0 if delta is not None else F_c > 0
    pushing = F_c > 0
    onsets = np.flatnonzero(pushing[1:] & ~pushing[:-1]) + 1
    n_onsets = int(onsets.size + (1 if pushing[0] else 0))
    t_contact = _first_crossing(t, delta if delta is not None else F_c)
    ev = _event_time(t, ts, "t_contact", "__none__")
    if ev is not None:
        t_contact = ev
    n_col = _col(ts, "n_onsets", required=False)
    if n_col is not None:
        n_onsets = int(round(n_col[-1]))
    rel = (lambda v: None if v is None or t_contact is None else v - t_contact)

    t_sensor = _event_time(t, ts, "t_sensor", "sensor")
    t_react = _event_time(t, ts, "t_react", "braking")

    x = _col(ts, "x", required=False)
    bistable = x is not None and np.isfinite(x).any()
    mode = t_backstop = stroke = None
    if bistable:
        if C2 is None:
            raise MetricsError("metrics of a bi-stable run need the back end-stop distance C2")
        back = x < -C2
        t_backstop = _first_crossing(t, -C2 - x) if back.any() else None
        ev = _event_time(t, ts, "t_backstop", "__none__")
        if ev is not None:
            t_backstop = ev
        stroke = bool(np.any(back & touching))
        if t_backstop is None:
            mode = 1
        else:
            t_still = _event_time(t, ts, "t_standstill", "__none__")
            v_c = _col(ts, "v_c", required=False)
            if t_still is None and t_react is not None and v_c is None:
                mode = None   # braked before the back end-stop or after: only the standstill time tells
                incomplete["mode"] = ("needs the commanded velocity v_c (or the standstill time t_standstill) to "
                                      "tell mode 2 from 3: " + signal_hint("v_c") + " (or t_standstill)")
            else:
                if t_still is None:
                    t_still = _standstill_time(t, v_c, t_react)
                mode = 2 if (t_still is not None and t_backstop >= t_still) else 3
    v_t = _col(ts, "v_t", required=False)
    if v_t is None:  # rigid end-effector: the tool is the flange
        v_t = _col(ts, "v_r", required=False)
    a_t = _col(ts, "a_t", required=False)
    if a_t is None:
        a_t = np.array([math.nan])
    peak_c = max(float(np.max(F_c)), _extreme(ts, "F_contact_max", np.max))
    if F_r is None and _col(ts, "F_robot_max", required=False) is None:
        peak_r = None
        incomplete["peak_robot_force"] = "needs the force on the robot F_robot: " + signal_hint("F_robot")
    else:
        peak_r = max(0.0 if F_r is None else float(np.max(np.abs(F_r))), abs(_extreme(ts, "F_robot_max", np.max)),
                     abs(_extreme(ts, "F_robot_min", np.min)))
    v_t_min = min(math.inf if v_t is None else float(np.min(v_t)), _extreme(ts, "v_t_min", np.min))
    if v_t is None and not math.isfinite(v_t_min):
        v_t_min = None
        incomplete["v_t_min"] = ("needs the tool velocity v_t (rigid end-effector: the flange velocity v_r): "
                                 + signal_hint("v_t") + " (or v_r)")
    def finite(v):
        return v if math.isfinite(v) else None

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
        "a_t_min_g": finite(min(float(np.min(a_t)), _extreme(ts, "a_t_min", np.min)) / G),
        "a_t_max_g": finite(max(float(np.max(a_t)), _extreme(ts, "a_t_max", np.max)) / G),
        "stroke_exceeded": stroke,
        # deepest penetration of the obstacle at the recorded points [m] (None without a delta signal)
        "delta_max": float(np.max(delta)) if touched and delta is not None and delta.size else None,
    }
    if not touched:
        out["note"] = NO_CONTACT
    if incomplete:
        out["incomplete"] = incomplete
    return out


def _extreme(ts, name: str, fn) -> float:
    """fn (np.max or np.min) of an optional per-step extreme column; 0 when absent (|peaks| are >= 0 anyway)."""
    a = _col(ts, name, required=False)
    if a is None or a.size == 0:
        return math.nan if name in ("v_t_min", "a_t_min", "a_t_max") else 0.0
    return float(fn(a))


def _standstill_time(t: np.ndarray, v_c: np.ndarray, t_react: float | None) -> float | None:
    """First time after the reaction at which the commanded velocity is back to zero [s]."""
    if t_react is None:
        return None
    idx = np.flatnonzero((t > t_react) & (np.abs(v_c) <= 1e-12))
    return float(t[idx[0]]) if idx.size else None


# ---------------------------------------------------------------- the comparison
def _bits(v):
    """A value with its floats as their bits (NaN one value; 0.0 and -0.0 told apart)."""
    if isinstance(v, float):
        return ("nan",) if v != v else ("f", v.hex())
    if isinstance(v, dict):
        return {k: _bits(x) for k, x in v.items()}
    return (type(v).__name__, v)


def _outcome(fn, ts, C2):
    try:
        return _bits(fn(ts, C2=C2))
    except Exception as exc:      # the same exception, the same message
        return ("raised", type(exc).__name__, str(exc))


def _same(ts, C2=None):
    new, old = _outcome(compute_metrics, ts, C2), _outcome(numpy_metrics, ts, C2)
    assert new == old
    return new


def _native(name):
    s = find_system(name)
    return replace(s, components=[replace(c, fmu=f"{c.fmu}_native_fmi2") for c in s.components])


@pytest.mark.parametrize("name", ["fig4", "fig5", "fig6", "fig12"])
def test_runs_of_the_paper(name):
    res = run_collision(_native(name))
    C2 = res.meta.get("C2")
    table = res.signal_columns()
    got = _same(table, C2)               # the Table: floats(), against NumPy on its arrays
    assert _same(res.signals(), C2) == got   # the DataFrame
    assert got[0] != "raised" if isinstance(got, tuple) else "peak_contact_force" in got
    for col in table:                    # the Table's floats are its arrays' values
        assert [x.hex() for x in table.floats(col)] == [float(x).hex() for x in table[col]]


def test_the_reference_solvers_series():
    from eecosim.models.reference import run_scenario
    from eecosim.models.scenarios import scenario

    sc = scenario("fig5")
    got = _same(run_scenario(sc).to_pandas(), sc.params.C2)
    assert got["mode"] == ("int", 1)


def test_a_run_that_ends_before_the_collision():
    from eecosim.engine.run import apply_overrides

    res = run_collision(apply_overrides(_native("fig5"), stop_time=0.5))
    got = _same(res.signal_columns(), res.meta["C2"])
    assert got["note"] == ("str", NO_CONTACT)


C2 = 0.015


def series(x_of_t, contact_windows=((1.0, 1.003),), t_react=1.05, t_still=1.10, n=6001):
    t = np.linspace(0.9, 1.5, n)
    F_c = np.zeros_like(t)
    for a, b in contact_windows:
        w = (t > a) & (t < b)
        F_c[w] = 100 * np.sin(np.pi * (t[w] - a) / (b - a))
    v_c = np.where(t < t_react, 0.2, np.clip(0.2 - 2 * (t - t_react), 0, None))
    v_c[t >= t_still] = 0.0
    return pd.DataFrame({"t": t, "F_contact": F_c, "F_robot": np.cos(t), "v_t": -t, "a_t": 3 * G * np.sin(t),
                         "x": x_of_t(t), "v_c": v_c, "t_react": np.where(t >= t_react, t_react, -1.0),
                         "t_sensor": np.where(t >= 1.02, 1.02, -1.0)})


def _cases():
    m1 = series(lambda t: 0.01 + 0 * t)
    yield "mode 1", m1, C2
    yield "mode 2", series(lambda t: 0.015 - 0.2 * (t - 1.0)), C2
    yield "mode 3", series(lambda t: 0.015 - 0.5 * (t - 1.0)), C2
    yield "bounces", series(lambda t: 0.01 + 0 * t, ((1.0, 1.003), (1.01, 1.012), (1.02, 1.021))), C2
    flags = m1.drop(columns=["t_react", "t_sensor"]).assign(sensor=lambda d: (d.t >= 1.02).astype(float),
                                                            braking=lambda d: (d.t >= 1.05).astype(float))
    yield "flags", flags, C2
    yield "no v_c", series(lambda t: 0.015 - 0.2 * (t - 1.0)).drop(columns=["v_c"]), C2
    yield "no F_robot, v_t", series(lambda t: 0.015 - 0.2 * (t - 1.0)).drop(columns=["F_robot", "v_t"]), C2
    yield "rigid", series(lambda t: 0 * t).drop(columns=["x", "v_t"]).assign(v_r=lambda d: -d.t), None
    yield "no C2", m1, None
    yield "no F_contact", m1.drop(columns=["F_contact"]), C2
    for col, bad in (("F_contact", math.nan), ("F_robot", math.inf), ("t", -math.inf)):
        d = m1.copy()
        d.loc[100, col] = bad
        yield f"{col} = {bad}", d, C2
    huge = m1.copy()
    huge["F_robot"] = 1e308           # finite values whose sum overflows
    yield "huge", huge, C2
    for col in ("v_t", "a_t", "x", "delta"):
        d = m1.copy()
        d[col] = 0.001 * np.arange(len(d)) - 1.0
        d.loc[200, col] = math.nan
        yield f"NaN in {col}", d, C2
    d = m1.copy()
    d["v_t"] = np.where(np.arange(len(d)) % 2, math.inf, -math.inf)
    yield "infinite v_t", d, C2
    ext = m1.assign(F_contact_max=m1.F_contact * 1.01, F_robot_max=2.0, F_robot_min=-3.0, v_t_min=-5.0,
                    a_t_min=-7.0 * G, a_t_max=8.0 * G, n_onsets=2.0, t_contact=np.where(m1.t > 1.0, 1.0, -1.0),
                    t_backstop=-1.0, t_standstill=-1.0)
    yield "per-step extremes", ext, C2
    yield "empty extremes", ext.iloc[:0].assign(t=[]), C2
    yield "no contact", m1.assign(F_contact=0.0, x=0.0), C2
    yield "one row", m1.iloc[:1], C2
    yield "ints", m1.assign(F_contact=(m1.F_contact > 50).astype(int), sensor=(m1.t > 1.2).astype(bool)), C2
    yield "no rows", m1.iloc[:0], C2


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_synthetic_series(case):
    _, df, c2 = case
    _same(df, c2)
    _same({k: df[k].to_numpy() for k in df.columns}, c2)          # a mapping of arrays


@pytest.mark.parametrize("case", [c for c in _cases() if c[0] in ("mode 2", "NaN in x", "ints", "no rows")],
                         ids=lambda c: c[0])
def test_a_table_of_list_rows_and_derived_columns(case):
    """A Table of the Python loop's rows (lists), with a derived column: floats() is what its arrays hold."""
    from eecosim.engine.observers import Table

    _, df, c2 = case
    cols = list(df.columns)
    rows = [[v.item() if hasattr(v, "item") else v for v in r] for r in df.itertuples(index=False)]
    t = Table(cols, rows, derived=[("delta", cols.index("x"), -2.0, 0.5)])
    _same(t, c2)
