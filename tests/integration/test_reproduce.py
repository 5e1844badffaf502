"""eecosim reproduce on one figure, and the statements table it writes.

One ``reproduce(["fig5"])`` (the reference, the co-simulation and the figure) serves the tests of what it writes:
it runs into a folder holding an older summary.md, as the README's main job does."""

import json

import pytest

from eecosim.paper.reproduce import reproduce
from eecosim.paper.statements import STATEMENTS

# summary.md of an earlier run: another figure's row, and rows of this one that must be refreshed
OLD_SUMMARY = ("# old\n\n## Wall time of this run (2 cores)\n\n| run | s |\n|---|---|\n"
               "| fig6 reference | 0.9 |\n| fig5 reference | 99.0 |\n| total | 72.2 |\n")


@pytest.fixture(scope="module")
def fig5(run_shared_dir, once):
    """(the run's wall times, its folder): reproduce fig5 into a folder holding :data:`OLD_SUMMARY`, once per test
    run (the xdist workers share the folder)."""
    root = run_shared_dir("reproduce-fig5")

    def make():
        (root / "summary.md").write_text(OLD_SUMMARY)
        return reproduce(["fig5"], out_root=root).wall

    return once(f"reproduce fig5 into {root}", make), root


def test_reproduce_fig5_writes_figure_metrics_and_summary(fig5):
    wall, tmp_path = fig5
    out = tmp_path / "fig5"
    assert (out / "fig5.png").stat().st_size > 10_000
    m = json.loads((out / "metrics.json").read_text())
    assert m["cosim"]["mode"] == m["reference"]["mode"] == 1
    assert abs(m["cosim"]["peak_contact_force"] / m["reference"]["peak_contact_force"] - 1) < 0.005
    summary = (tmp_path / "summary.md").read_text()
    row = next(line for line in summary.splitlines() if line.startswith("| S4 "))
    assert "116.5 ms" in row and row.rstrip().endswith("| agrees |")
    # statements needing runs that were not made say so, none is silently dropped
    not_run = [line for line in summary.splitlines() if line.startswith("| S") and line.endswith("| not run |")]
    assert len(not_run) == sum(1 for s in STATEMENTS if not set(s.needs) <= {"fig5"})
    assert "timeseries.cosim.csv" in {p.name for p in out.iterdir()}
    assert wall["fig5 co-simulation"] > 0


def test_failed_map_points_are_reported_not_hidden(tmp_path, monkeypatch, capsys):
    """A grid whose co-simulation points fail: said on stderr, above the summary's table, and by the exit code;
    the statements that needed them are 'co-simulation missing', not 'agrees'."""
    import eecosim.studies.runner as sweep
    from eecosim.cli import main

    real = sweep.run_sweep

    def failing_cosim(points, task, out_dir, **kw):
        if task == "cosim":
            return [{"point": p, "status": "failed", "error": "FmuLoadError: injected", "metrics": None}
                    for p in points]
        return real(points, task, out_dir, **kw)

    import eecosim.paper.reproduce as rep
    import eecosim.paper.statements as st

    monkeypatch.setattr(sweep, "run_sweep", failing_cosim)
    # a smaller map than the paper's (2 m_t x 3 V_c reference points): what is checked is the reporting
    monkeypatch.setitem(rep.GRIDS, "vm", ("fig5", "m_t", [0.25, 1.0]))
    for mod in (rep, st):
        monkeypatch.setattr(mod, "V_C", [0.05, 0.15, 0.3])
    assert main(["reproduce", "fig7", "--out", str(tmp_path), "--workers", "1"]) == 1
    err = capsys.readouterr().err   # 2 m_t x 41 V_c co-simulation points
    assert "82 of 82 points of grid vm (cosim) failed; first: FmuLoadError: injected" in err
    summary = (tmp_path / "summary.md").read_text()
    assert "**Failed points** (left out of the maps): grid vm cosim: 82 of 82 (FmuLoadError: injected)" in summary
    rows = {line.split(" | ")[0].strip("| "): line for line in summary.splitlines() if line.startswith("| S")}
    assert rows["S17"].rstrip(" |").endswith("co-simulation missing")


def test_reproducing_one_figure_keeps_the_wall_times_of_the_others(fig5):
    """The README's main job (reproduce fig5) refreshes its rows of the summary's wall-time table only."""
    _, tmp_path = fig5
    text = (tmp_path / "summary.md").read_text()
    rows = dict(line.strip("|").replace(" ", "").split("|")[:2] for line in text.split("## Wall time", 1)[1].splitlines()
                if line.startswith("| ") and not line.startswith("| run"))
    assert rows["fig6reference"] == "0.9"                       # another figure's row, kept
    assert float(rows["fig5reference"]) < 99.0 and "fig5co-simulation" in rows   # this run's, refreshed
    assert float(rows["total"]) < 72.2 and "building the FMUs (when stale)".replace(" ", "") in rows
