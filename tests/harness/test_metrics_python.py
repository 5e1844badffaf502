"""The collision metrics' two formulations (issue 25), on Python floats (what ``eecosim run`` computes: it does not
import NumPy) and with NumPy (the module's first formulation, used wherever NumPy is loaded), give the same values
bit for bit: on the paper's co-simulation runs (a run's Table and its DataFrame), the reference solver's series,
and synthetic series with NaN, infinities, missing and empty columns; errors have the same type and message."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from eecosim.paper import metrics
from eecosim.paper.metrics import G, NO_CONTACT
from eecosim.paper.collision import run_collision
from eecosim.paper.systems import find_system
from tests.harness.test_metrics import C2, series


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
    py, np_ = _outcome(metrics._python_metrics, ts, C2), _outcome(metrics._numpy_metrics, ts, C2)
    assert py == np_
    assert _outcome(metrics.compute_metrics, ts, C2) == np_    # (NumPy is loaded here: its formulation)
    return py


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


def test_the_reference_solvers_series(reference):
    sc, _, df, _ = reference("fig5")
    got = _same(df, sc.params.C2)
    assert got["mode"] == ("int", 1)


def test_a_run_that_ends_before_the_collision():
    from eecosim.engine.run import apply_overrides

    res = run_collision(apply_overrides(_native("fig5"), stop_time=0.5))
    got = _same(res.signal_columns(), res.meta["C2"])
    assert got["note"] == ("str", NO_CONTACT)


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
