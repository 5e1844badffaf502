"""Metrics on synthetic time series: each working mode, bounces, event-time columns, bad input."""

import numpy as np
import pandas as pd
import pytest

from eecosim.paper.metrics import G, METRIC_KEYS, MetricsError, compute_metrics, format_table

C2 = 0.015


def series(x_of_t, contact_windows=((1.0, 1.003),), t_react=1.05, t_still=1.10, n=6001):
    """A synthetic run: contact pulses in ``contact_windows``, the slider at x_of_t(t), braking from t_react."""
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


def test_mode1_when_backstop_never_reached():
    m = compute_metrics(series(lambda t: 0.01 + 0 * t), C2=C2)
    assert m["mode"] == 1 and m["t_backstop"] is None
    assert m["t_contact"] == pytest.approx(1.0, abs=1e-4)
    assert m["t_detect"] == pytest.approx(0.02, abs=1e-4)
    assert m["t_react"] == pytest.approx(0.05, abs=1e-4)


def test_mode2_backstop_after_standstill():
    m = compute_metrics(series(lambda t: 0.015 - 0.2 * (t - 1.0)), C2=C2)  # x = -C2 at t = 1.15 > 1.10
    assert m["mode"] == 2
    assert m["t_backstop"] == pytest.approx(0.15, abs=1e-4)


def test_mode3_backstop_while_robot_moves():
    m = compute_metrics(series(lambda t: 0.015 - 0.5 * (t - 1.0)), C2=C2)  # x = -C2 at t = 1.06 < 1.10
    assert m["mode"] == 3
    assert m["t_backstop"] == pytest.approx(0.06, abs=1e-4)


def test_bounces_peaks_and_accelerations():
    m = compute_metrics(series(lambda t: 0.01 + 0 * t, ((1.0, 1.003), (1.01, 1.012), (1.02, 1.021))), C2=C2)
    assert m["n_onsets"] == 3
    assert m["peak_contact_force"] == pytest.approx(100, rel=1e-3)
    assert m["peak_robot_force"] == pytest.approx(np.cos(0.9), rel=1e-12)  # |cos t| on [0.9, 1.5]
    assert set(m) == set(METRIC_KEYS)
    assert "peak_contact_force" in format_table(m)


def test_flags_used_without_event_time_columns():
    df = series(lambda t: 0.01 + 0 * t).drop(columns=["t_react", "t_sensor"])
    df["sensor"] = (df.t >= 1.02).astype(float)
    df["braking"] = (df.t >= 1.05).astype(float)
    m = compute_metrics(df, C2=C2)
    assert m["t_detect"] == pytest.approx(0.02, abs=2e-4)
    assert m["t_react"] == pytest.approx(0.05, abs=2e-4)


def test_missing_column_and_nan_are_named():
    df = series(lambda t: 0.01 + 0 * t)
    with pytest.raises(MetricsError, match="no column 'F_contact'.*add F_contact = \"<variable>\" to the signals"):
        compute_metrics(df.drop(columns=["F_contact"]), C2=C2)
    df.loc[100, "F_contact"] = np.nan
    with pytest.raises(MetricsError, match="'F_contact' is not finite at t = 0.91"):
        compute_metrics(df, C2=C2)
    with pytest.raises(MetricsError, match="need the back end-stop distance C2"):
        compute_metrics(series(lambda t: 0.01 + 0 * t))


def test_a_run_that_ends_before_the_collision_claims_no_mode_and_no_penetration():
    """fig5 stopped at 0.5 s (contact at 0.85 s): no working mode, no penetration, and a note saying why."""
    from eecosim.engine.run import apply_overrides
    from eecosim.paper.collision import run_collision
    from eecosim.paper.metrics import NO_CONTACT, format_table
    from eecosim.paper.systems import find_system

    m = run_collision(apply_overrides(find_system("fig5"), stop_time=0.5)).metrics()
    assert m["t_contact"] is None and m["n_onsets"] == 0 and m["peak_contact_force"] == 0.0
    assert m["mode"] is None and m["delta_max"] is None and m["stroke_exceeded"] is None
    assert m["note"] == NO_CONTACT and format_table(m).endswith(f"note: {NO_CONTACT}")
    full = run_collision(apply_overrides(find_system("fig5"), stop_time=1.0)).metrics()
    assert full["mode"] == 1 and full["delta_max"] > 0 and "note" not in full    # with the collision, as before


def test_a_metric_without_its_signal_is_none_with_the_signals_entry_to_add():
    """Issue 16: a series without v_c (and without t_standstill) cannot tell mode 2 from 3; without F_robot there is
    no peak robot force, without v_t (and v_r) no v_t_min. The rest is computed."""
    mode2 = series(lambda t: 0.015 - 0.2 * (t - 1.0))
    m = compute_metrics(mode2.drop(columns=["v_c"]), C2=C2)
    assert m["mode"] is None and m["t_backstop"] == pytest.approx(0.15, abs=1e-4)
    assert list(m["incomplete"]) == ["mode"]
    assert 'add v_c = "<variable>" to the signals table' in m["incomplete"]["mode"]
    assert "not computed: mode: needs the commanded velocity v_c" in format_table(m)
    m = compute_metrics(mode2.drop(columns=["F_robot", "v_t"]), C2=C2)
    assert m["mode"] == 2 and m["peak_robot_force"] is None and m["v_t_min"] is None
    assert set(m["incomplete"]) == {"peak_robot_force", "v_t_min"}
    assert 'add F_robot = "<variable>"' in m["incomplete"]["peak_robot_force"]
    assert m["peak_contact_force"] == pytest.approx(100, rel=1e-3)
    # mode 1 needs no v_c, and a rigid run (no x) takes v_r for the tool velocity: complete
    m = compute_metrics(series(lambda t: 0.01 + 0 * t).drop(columns=["v_c"]), C2=C2)
    assert m["mode"] == 1 and "incomplete" not in m
    rigid = series(lambda t: 0 * t).drop(columns=["x", "v_t"]).assign(v_r=lambda d: -d.t)
    assert "incomplete" not in compute_metrics(rigid)
