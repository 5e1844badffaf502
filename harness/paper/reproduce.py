"""Reproducing the paper: every simulation figure, co-simulated from our FMUs with the reference alongside.

``eecosim reproduce [NAME ...|all]`` writes ``results/NAME/`` (figure ``NAME.png``, ``metrics.json`` or
``map.csv``; bulky time series as ``timeseries.*`` are git-ignored) and ``results/summary.md``: every quantitative
statement of sections 3-5 next to our co-simulation and reference values, with a verdict.

Names: time histories ``fig4``, ``fig5``, ``fig6``, ``fig12``, ``fig13`` (Fig. 6 and 12 compared), ``prototype``
(Figs. 17b, 19b, 20); maps ``fig7`` (peak contact force vs V_c and m_t), ``fig8`` (vs V_c and k_c), ``fig9``
(vs V_c and k_b), ``fig10`` (vs V_c and DT), ``fig11`` (peak robot force vs V_c and m_t, working modes),
``fig14`` (peak robot force vs V_c and DT). Maps share grids (7 and 11, 10 and 14), run once on the sweep engine.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from eecosim.models.scenarios import scenario

from eecosim.paper.grids import GRIDS, V_C, V_C_COSIM  # noqa: F401  (V_C, V_C_COSIM: part of this module's API)
from eecosim.paper.metrics import compute_metrics
from eecosim.fmus import builtin
from eecosim.engine.results import write_csv, write_json

TIME_HISTORIES = {
    "fig4": ("fig4", ("velocity", "contact"), "Fig. 4 - rigid end-effector, V_c = 0.05 m/s"),
    "fig5": ("fig5", ("velocity", "forces"), "Fig. 5 - bi-stable end-effector, V_c = 0.05 m/s"),
    "fig6": ("fig6", ("velocity", "forces"), "Fig. 6 - bi-stable end-effector, V_c = 0.25 m/s"),
    "fig12": ("fig12", ("velocity", "forces"), "Fig. 12 - bi-stable end-effector, V_c = 0.20 m/s (scenario 2)"),
    "prototype": ("prototype", ("velocity", "acceleration", "contact"),
                  "Prototype (Table 4): Fig. 17b velocities, Fig. 19b acceleration, Fig. 20 contact force"),
}
MAPS = {   # name -> (grid, metric, label, with working modes)
    "fig7": ("vm", "peak_contact_force", "maximum contact force [N]", False),
    "fig8": ("vk", "peak_contact_force", "maximum contact force [N]", False),
    "fig9": ("vkb", "peak_contact_force", "maximum contact force [N]", False),
    "fig10": ("vdt", "peak_contact_force", "maximum contact force [N]", False),
    "fig11": ("vm", "peak_robot_force", "maximum force on the robot [N]", True),
    "fig14": ("vdt", "peak_robot_force", "maximum force on the robot [N]", True),
}
SERIES_LABELS = {"m_t": ("m_t", 1.0, " kg"), "k_c": ("k_c", 1.0, " N/m^1.5"), "k_b": ("k_b", 1.0, " N/m"),
                 "DT": ("DT", 1e3, " ms")}
ALL = tuple(TIME_HISTORIES) + ("fig13",) + tuple(MAPS)


@dataclass
class Context:
    """What the runs produced: per scenario (reference frame, metrics), (co-simulation frame, metrics); per grid
    a table of both sources."""

    ref: dict = field(default_factory=dict)
    cos: dict = field(default_factory=dict)
    maps: dict = field(default_factory=dict)
    wall: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)   # "grid source" -> (failed points, points, first error)
    resumed: dict = field(default_factory=dict)  # wall-time key -> (points stored before, points) of a resumed sweep
    cosim: bool = True                           # the co-simulation was asked for


def run_time_history(name: str, ctx: Context, out_root: Path, cosim: bool = True) -> None:
    """Reference and co-simulation of a scenario into ``ctx`` and ``out_root/<scenario>/``."""
    if name in ctx.ref:
        return
    from eecosim.models.reference import run_scenario

    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import find_system

    sc = scenario(name)
    out = out_root / name
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rdf = run_scenario(sc).to_pandas()
    ctx.wall[f"{name} reference"] = time.perf_counter() - t0
    rm = compute_metrics(rdf, C2=sc.params.C2)
    ctx.ref[name] = (rdf, rm)
    write_csv(out / "timeseries.reference.csv", rdf)
    metrics = {"reference": rm}
    if cosim:
        t0 = time.perf_counter()
        res = run_collision(find_system(name))
        ctx.wall[f"{name} co-simulation"] = time.perf_counter() - t0
        cdf = res.signals()
        cm = res.metrics()
        ctx.cos[name] = (cdf, cm)
        write_csv(out / "timeseries.cosim.csv", cdf)
        metrics["cosim"] = cm
        metrics["cosim_settings"] = {k: res.meta[k] for k in ("step", "algorithm", "order", "coupling")}
    write_json(out / "metrics.json", metrics)


def _map_task_points(grid: str, source: str = "reference") -> list[dict]:
    """The points of a map: the reference at the 11 V_c of :data:`V_C`, the co-simulation at the 41 of
    :data:`V_C_COSIM` (the curves of the figures; the statements compare both sources at V_C)."""
    base, par, values = GRIDS[grid]
    return [{"V_c": v, par: w} for w in values for v in (V_C_COSIM if source == "cosim" else V_C)]


def grid_label(grid: str, source: str) -> str:
    """What a map's sweep counts, for its progress line: e.g. 'fig7, fig11 (V_c x m_t): co-simulation'."""
    figs = ", ".join(n for n, spec in MAPS.items() if spec[0] == grid)
    return f"{figs} (V_c x {GRIDS[grid][1]}): {'reference' if source == 'reference' else 'co-simulation'}"


def run_grid(grid: str, ctx: Context, out_root: Path, workers: int | None, scheduler: str | None,
             cosim: bool = True) -> pd.DataFrame:
    """Both sources over a grid on the sweep engine (resumable under ``out_root/_sweeps/``); a table."""
    if grid in ctx.maps:
        return ctx.maps[grid]
    from eecosim.studies.runner import run_sweep
    from eecosim.studies.store import read_records

    base, par, _ = GRIDS[grid]
    rows = []
    sources = [("reference", "reference")] + ([("cosim", "cosim")] if cosim else [])
    for source, task in sources:
        points = _map_task_points(grid, source)
        folder = out_root / "_sweeps" / f"{grid}-{source}"
        stored = {r["id"] for r in read_records(folder) if r["status"] == "ok"}
        t0 = time.perf_counter()
        records = run_sweep(points, task=task, scenario_name=base, out_dir=folder,
                            workers=workers, scheduler=scheduler, label=grid_label(grid, source))
        ctx.wall[f"grid {grid} {source}"] = time.perf_counter() - t0
        reused = sum(r.get("id") in stored for r in records)
        if reused:
            ctx.resumed[f"grid {grid} {source}"] = (reused, len(records))
        bad = [r for r in records if r["status"] != "ok"]
        if bad:  # never a silent hole in a map: said here, in summary.md, and the maps leave the points out
            ctx.failed[f"{grid} {source}"] = (len(bad), len(records), str(bad[0].get("error"))[:300])
            print(f"eecosim reproduce: {len(bad)} of {len(records)} points of grid {grid} ({source}) failed; first: "
                  f"{bad[0].get('error')}", file=sys.stderr)
        for rec in records:
            row = {"source": source, **rec["point"], "status": rec["status"]}
            if rec["status"] == "ok":
                row.update(rec["metrics"])
            else:
                row["error"] = rec.get("error")
            rows.append(row)
    table = pd.DataFrame(rows)
    ctx.maps[grid] = table
    return table


def reproduce(names=("all",), out_root: str | Path = "results", workers: int | None = None,
              scheduler: str | None = None, cosim: bool = True) -> Context:
    """Run the named figures (or all), write their outputs and ``summary.md``; returns the context."""
    from eecosim.paper import figures

    names = list(ALL) if "all" in names else list(names)
    unknown = [n for n in names if n not in ALL]
    if unknown:
        raise ValueError(f"unknown figure(s) {', '.join(unknown)}; known: {', '.join(ALL)}, all")
    out_root = Path(out_root)
    ctx = Context(cosim=cosim)
    t_all = time.perf_counter()
    if cosim:   # the FMUs are built (when missing or stale) before any run is timed
        builtin.builtin_fmus()
        ctx.wall["building the FMUs (when stale)"] = time.perf_counter() - t_all
    for name in names:
        if name in TIME_HISTORIES:
            scen, panels, title = TIME_HISTORIES[name]
            run_time_history(scen, ctx, out_root, cosim)
            rdf, rm = ctx.ref[scen]
            cdf = ctx.cos.get(scen, (None, None))[0]
            figures.time_history(rdf, cdf, rm, panels, out_root / scen / f"{name}.png", title)
        elif name == "fig13":
            for s in ("fig12", "fig6"):
                run_time_history(s, ctx, out_root, cosim)
            frames = {f"V_c = {scenario(s).params.V_c:g} m/s": (ctx.ref[s][0], ctx.cos.get(s, (None,))[0],
                                                                 ctx.ref[s][1]) for s in ("fig12", "fig6")}
            figures.velocity_comparison(frames, out_root / "fig13" / "fig13.png",
                                        "Fig. 13 - end-effector velocity, scenario 2 (0.20 m/s) and 3 (0.25 m/s)")
        else:
            grid, metric, label, modes = MAPS[name]
            table = run_grid(grid, ctx, out_root, workers, scheduler, cosim)
            _, par, _ = GRIDS[grid]
            out = out_root / name
            out.mkdir(parents=True, exist_ok=True)
            cols = ["source", "V_c", par, metric] + (["mode", "t_backstop"] if modes else []) + ["stroke_exceeded"]
            ok = table[table["status"] == "ok"]
            write_csv(out / "map.csv", ok[[c for c in cols if c in ok]], float_format="%.6g")
            sl, scale, unit = SERIES_LABELS[par]
            figures.parameter_map(ok, "V_c", par, metric, out / f"{name}.png",
                                  f"{name.replace('fig', 'Fig. ')} - {label} vs V_c and {sl}",
                                  x_label="robot velocity V_c [m/s]", series_label=sl, series_scale=scale,
                                  series_unit=unit, metric_label=label, modes=modes)
    ctx.wall["total"] = time.perf_counter() - t_all
    from eecosim.paper.statements import write_summary

    write_summary(ctx, out_root / "summary.md", names)
    return ctx
