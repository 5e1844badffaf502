"""The eecosim command line, run as a user runs it (``python -m eecosim.cli ARGS``: a child forked from a
pre-imported interpreter, tests/zygote.py, which is what that fresh interpreter would be without its imports)."""

import json
import os

import pytest

from eecosim.paper.metrics import METRIC_KEYS


@pytest.fixture
def run(zygote):
    """run(*args, env=None) -> the completed ``python -m eecosim.cli *args`` in this folder (stdout, stderr,
    returncode)."""
    def run(*args, env=None):
        return zygote(env).run(list(args), cwd=os.getcwd(), env=env, module="eecosim.cli", timeout=300)
    return run


def test_reference_json_has_the_metric_keys(run):
    r = run("reference", "fig5", "--json", "--set", "DT=0.02")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert list(m) == list(METRIC_KEYS)
    assert m["mode"] == 1
    assert m["t_react"] - m["t_detect"] == pytest.approx(0.02, abs=1e-12)


def test_reference_writes_results_and_figure(tmp_path, run):
    out = tmp_path / "fig12"
    r = run("reference", "fig12", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "peak_contact_force" in r.stdout and "mode" in r.stdout
    for name in ("timeseries.csv", "metrics.json", "meta.json", "fig12.png"):
        assert (out / name).stat().st_size > 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["params"]["V_c"] == 0.2 and meta["versions"]["numpy"]
    assert json.loads((out / "metrics.json").read_text())["mode"] == 2


@pytest.mark.parametrize("args,fragment", [
    (("reference", "fig5", "--set", "m_t=-1"), "parameter m_t must be > 0"),
    (("reference", "fig5", "--set", "V_c"), "--set expects NAME=VALUE"),
    (("reference", "fig5", "--set", "V_c=fast"), "--set V_c: value 'fast' is not a number"),
    (("reference", "fig9"), "unknown scenario 'fig9'"),
])
def test_bad_input_one_clear_line(args, fragment, run):
    r = run(*args)
    assert r.returncode == 2
    assert fragment in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_run_prints_metrics_and_writes_results(tmp_path, run):
    out = tmp_path / "cosim"
    r = run("run", "fig5", "--stop", "1.0", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert list(m) == list(METRIC_KEYS) and m["mode"] == 1 and m["n_onsets"] >= 2
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == "gauss-seidel" and meta["step"] == 0.001
    assert all(len(f["sha256"]) == 64 for f in meta["fmus"].values())
    assert (out / "fig5.png").stat().st_size > 0 and (out / "timeseries.csv").stat().st_size > 0


def test_run_refuses_a_step_that_does_not_divide(run):
    r = run("run", "fig5", "--step", "0.003")
    assert r.returncode == 2 and "does not divide the simulated time 1.45 s" in r.stderr
    assert "steps that would" in r.stderr


def test_info_lists_variables(run):
    from eecosim.fmus.build import ensure_fmus
    r = run("info", str(ensure_fmus()["Robot"]))
    assert r.returncode == 0, r.stderr
    assert "t_react" in r.stdout and "m/s^2" in r.stdout and "FMI 2.0 co-simulation" in r.stdout


def test_a_run_of_an_ssp_leaves_nothing_in_the_temporary_folder(tmp_path, run):
    """The SSP is extracted into a folder private to the process; ``eecosim`` leaves with os._exit after FMUs ran
    (entry), so it removes that folder itself: the exit handlers that would have do not run."""
    ssp, tmp = tmp_path / "fig5.ssp", tmp_path / "tmp"
    tmp.mkdir()
    assert run("export-ssp", "fig5", str(ssp)).returncode == 0
    r = run("run", str(ssp), "--stop", "0.05", "--json", env={**os.environ, "TMPDIR": str(tmp)})
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp)) == []
