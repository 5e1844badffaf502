"""Figures laid out like the paper's: time histories (Figs. 4-6, 12, 13, 17b, 19b, 20) and parameter maps
(Figs. 7-11, 14), co-simulation (solid) next to the monolithic reference (dashed). Reads data; never simulates.

Time-history frames use the metrics' column names (``t``, ``v_c``, ``v_r``, ``v_t``, ``F_contact``, ``F_robot``,
``a_t``); a co-simulation frame's per-step extremes (``F_contact_max``) are drawn as the contact force so that a
3 ms contact sampled every 1 ms keeps its peak.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harness.paper.metrics import G  # noqa: E402

REF_STYLE = dict(ls="--", lw=1.0, alpha=0.9)
COS_STYLE = dict(ls="-", lw=1.1)


def _window(df, t_contact, before, after):
    t = np.asarray(df["t"])
    if t_contact is None:
        return np.ones_like(t, dtype=bool)
    return (t >= t_contact - before) & (t <= t_contact + after)


def _col(df, name, sel):
    return np.asarray(df[name], dtype=float)[sel]


def _contact_force(df, sel):
    if "F_contact_max" in df:
        return _col(df, "F_contact_max", sel)
    return _col(df, "F_contact", sel)


def _save(fig, path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def time_history(ref, cos, m_ref, panels: tuple[str, ...], path, title: str, window=(0.05, 0.45)):
    """Panels: 'velocity' (v_c, v_r, v_t), 'contact' (contact force), 'forces' (contact and robot force),
    'robot' (robot force), 'acceleration' (tool acceleration in g). ``ref``/``cos``: frames (``cos`` may be None)."""
    tc = m_ref.get("t_contact")
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.9 * len(panels)), sharex=True, constrained_layout=True,
                             squeeze=False)
    axes = axes[:, 0]
    for ax, panel in zip(axes, panels):
        for df, style, tag in ((ref, REF_STYLE, "reference"), (cos, COS_STYLE, "co-simulation")):
            if df is None:
                continue
            sel = _window(df, tc, *window)
            t = _col(df, "t", sel)
            if panel == "velocity":
                ax.plot(t, _col(df, "v_c", sel), color="k", label=rf"$\dot x_c$ {tag}", **style)
                ax.plot(t, _col(df, "v_r", sel), color="C0", label=rf"$\dot x_r$ {tag}", **style)
                if "v_t" in df and "x" in df:
                    ax.plot(t, _col(df, "v_t", sel), color="C3", label=rf"$\dot x_t$ {tag}", **style)
                ax.set_ylabel("velocity [m/s]")
            elif panel in ("contact", "forces"):
                ax.plot(t, _contact_force(df, sel), color="C3", label=f"contact force, {tag}", **style)
                if panel == "forces":
                    ax.plot(t, _col(df, "F_robot", sel), color="C0", label=f"force on the robot, {tag}", **style)
                ax.set_ylabel("force [N]")
            elif panel == "robot":
                ax.plot(t, _col(df, "F_robot", sel), color="C0", label=f"force on the robot, {tag}", **style)
                ax.set_ylabel("force [N]")
            elif panel == "acceleration":
                ax.plot(t, _col(df, "a_t", sel) / G, color="C7", label=f"tool acceleration, {tag}", **style)
                ax.set_ylabel("acceleration [g]")
        if tc is not None:
            for key, label, c in (("t_detect", "detection", "C1"), ("t_react", "reaction", "C4")):
                if m_ref.get(key) is not None:
                    ax.axvline(tc + m_ref[key], color=c, lw=0.7, ls=":")
            ax.axvline(tc, color="C2", lw=0.7, ls=":")
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]  (dotted: collision, detection, reaction)")
    fig.suptitle(title)
    return _save(fig, path)


def velocity_comparison(frames: dict[str, tuple], path, title: str, window=(0.05, 0.45)):
    """Fig. 13: tool velocity of several runs, time relative to each run's contact onset.
    ``frames``: label -> (reference frame, co-simulation frame or None, reference metrics)."""
    fig, ax = plt.subplots(figsize=(8, 3.6), constrained_layout=True)
    for i, (label, (ref, cos, m)) in enumerate(frames.items()):
        tc = m["t_contact"]
        for df, style, tag in ((ref, REF_STYLE, "reference"), (cos, COS_STYLE, "co-simulation")):
            if df is None:
                continue
            sel = _window(df, tc, *window)
            ax.plot(_col(df, "t", sel) - tc, _col(df, "v_t", sel), color=f"C{i}", label=f"{label}, {tag}", **style)
    ax.set_xlabel("time from contact onset [s]")
    ax.set_ylabel(r"$\dot x_t$ [m/s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


MODE_MARKERS = {1: "o", 2: "s", 3: "^", None: "x"}


def parameter_map(table, x: str, series: str, metric: str, path, title: str, *, x_label: str, series_label: str,
                  metric_label: str, series_scale: float = 1.0, series_unit: str = "", modes: bool = False):
    """A map as lines: ``metric`` against ``x``, one line per value of ``series``; co-simulation solid with markers
    (shape = working mode when ``modes``), reference dashed. ``table``: DataFrame with columns x, series,
    'source' ('cosim' / 'reference'), metric (and 'mode')."""
    fig, ax = plt.subplots(figsize=(8, 4.6), constrained_layout=True)
    values = sorted(table[series].unique())
    for i, v in enumerate(values):
        for source, style in (("reference", REF_STYLE), ("cosim", COS_STYLE)):
            sub = table[(table[series] == v) & (table["source"] == source)].sort_values(x)
            if sub.empty:
                continue
            label = f"{series_label} = {v * series_scale:g}{series_unit}" if source == "cosim" else None
            ax.plot(sub[x], sub[metric], color=f"C{i}", label=label, **style)
            if source == "cosim":
                if modes:
                    for mode, mk in MODE_MARKERS.items():
                        s = sub[sub["mode"].apply(lambda m: m == mode if mode is not None else m is None)]
                        ax.plot(s[x], s[metric], mk, color=f"C{i}", ms=6, mfc="none" if mode == 1 else f"C{i}")
                else:
                    ax.plot(sub[x], sub[metric], "o", color=f"C{i}", ms=4)
    if modes:
        for mode, mk in MODE_MARKERS.items():
            if mode is not None:
                ax.plot([], [], mk, color="grey", mfc="none" if mode == 1 else "grey", label=f"working mode {mode}")
    ax.plot([], [], color="grey", **REF_STYLE, label="reference (dashed)")
    ax.set_xlabel(x_label)
    ax.set_ylabel(metric_label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.suptitle(title)
    return _save(fig, path)
