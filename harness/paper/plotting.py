"""Figures laid out like the paper's (Figs. 4-6, 12, 19-20). Reads time series; never runs a simulation."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harness.paper.metrics import G  # noqa: E402


def plot_collision(df, metrics: dict, path: str | Path, title: str = "", window: tuple[float, float] = (0.05, 0.45)):
    """Velocities (a), forces (b) and slider coordinate / tool acceleration (c) around the contact; writes a PNG.

    ``df``: time series with the columns of :mod:`harness.paper.metrics`; ``window``: seconds shown before and after
    the contact onset.
    """
    t = np.asarray(df["t"])
    tc = metrics.get("t_contact")
    lo, hi = (t[0], t[-1]) if tc is None else (max(t[0], tc - window[0]), min(t[-1], tc + window[1]))
    sel = (t >= lo) & (t <= hi)
    ts = t[sel]
    bistable = "x" in df and np.isfinite(np.asarray(df["x"], dtype=float)).any()
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    ax = axes[0]
    ax.plot(ts, np.asarray(df["v_c"])[sel], "k--", lw=1, label=r"$\dot x_c$ (command)")
    ax.plot(ts, np.asarray(df["v_r"])[sel], "C0", lw=1.2, label=r"$\dot x_r$ (robot)")
    if bistable:
        ax.plot(ts, np.asarray(df["v_t"])[sel], "C3", lw=1, label=r"$\dot x_t$ (end-effector)")
    ax.set_ylabel("velocity [m/s]")
    ax.set_title("(a) velocity profiles")
    if tc is not None:
        marks = [("collision", 0.0, "C2")]
        for key, label, c in (("t_detect", "detection", "C1"), ("t_react", "reaction", "C4")):
            if metrics.get(key) is not None:
                marks.append((label, metrics[key], c))
        for label, dt, c in marks:
            for a in axes:
                a.axvline(tc + dt, color=c, lw=0.8, ls=":")
            ax.annotate(label, (tc + dt, ax.get_ylim()[1]), color=c, fontsize=8, rotation=90, va="top", ha="right")
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[1]
    ax.plot(ts, np.asarray(df["F_contact"])[sel], "C3", lw=1, label="contact force")
    if bistable:
        ax.plot(ts, np.asarray(df["F_robot"])[sel], "C0", lw=1, label="force on the robot")
    ax.set_ylabel("force [N]")
    ax.set_title(f"(b) forces - peak contact {metrics['peak_contact_force']:.3g} N, "
                 f"peak on robot {metrics['peak_robot_force']:.3g} N")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    if bistable:
        ax.plot(ts, np.asarray(df["x"])[sel] * 1e3, "C5", lw=1, label="slider x")
        ax.axhline(0.0, color="grey", lw=0.6)
        ax.set_ylabel("slider x [mm]")
        mode = metrics.get("mode")
        ax.set_title(f"(c) slider coordinate - working mode {mode}")
        ax2 = ax.twinx()
        ax2.plot(ts, np.asarray(df["a_t"])[sel] / G, "C7", lw=0.6, alpha=0.7, label="tool acceleration")
        ax2.set_ylabel("tool acceleration [g]")
    else:
        ax.plot(ts, np.asarray(df["a_t"])[sel] / G, "C7", lw=0.8)
        ax.set_ylabel("acceleration [g]")
        ax.set_title("(c) flange acceleration")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
