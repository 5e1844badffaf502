"""eecosim reproduce on one figure, and the statements table it writes."""

import json

from harness.reproduce import reproduce
from harness.statements import STATEMENTS


def test_reproduce_fig5_writes_figure_metrics_and_summary(tmp_path):
    ctx = reproduce(["fig5"], out_root=tmp_path)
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
    assert ctx.wall["fig5 co-simulation"] > 0
