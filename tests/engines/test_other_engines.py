"""Our three FMUs (Robot, BistableEndEffector, RigidEndEffector), as the Fig. 5 and Fig. 4 systems exported to
.ssp, run in other co-simulation engines: libcosim (libcosimpy), Ecos from Python (ecospy) and Ecos's ``ecos``
command-line program, a non-Python host that needs libpython preloaded for pythonfmu FMUs.

Those engines step both FMUs over [t, t + h] with inputs held from t (Jacobi) and pass the sampled force. They are
compared with our harness at the same step (1 ms) and the same plain coupling (Jacobi, sampled). Target (issue 7):
peak forces within 1 %; they agree to the 6 significant digits of Ecos's CSV, so the assertions are 1e-4."""

from __future__ import annotations

import functools

import pytest

from harness.paper.engines import libpython_path, metrics_of, run_ecos_cli, run_ecospy, run_libcosim, system_outputs
from harness.engine.run import apply_overrides
from harness.paper.collision import run_system
from harness.paper.scenarios import find_system
from harness.engine.formats.ssp import save_ssp

STEP = 1e-3
STOP = {"fig5": 1.1, "fig4": 1.0}    # both include the contact (0.85 s) and the reaction
PEAKS = ("peak_contact_force", "peak_robot_force")


def plain(name: str):
    """Our system with the plain coupling the other engines use: Jacobi, sampled force."""
    s = apply_overrides(find_system(name), stop_time=STOP[name], step=STEP, algorithm="jacobi")
    for c in s.connections:
        c.coupling = None
    s.coupling, s.order = "sampled", None
    return s


@functools.lru_cache(maxsize=None)
def ours(name: str) -> dict:
    return run_system(plain(name)).metrics()


@pytest.fixture(scope="module")
def ssp(tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp")
    return {name: save_ssp(plain(name), d / f"{name}.ssp") for name in STOP}


def C2(name):
    return find_system(name).component("ee").parameters.get("C2")


def check(m, ref, rel=1e-4):
    for key in PEAKS:
        assert m[key] == pytest.approx(ref[key], rel=rel), key
    assert m["t_react"] == pytest.approx(ref["t_react"], abs=2e-6)   # Ecos's CSV holds 6 digits
    assert m["mode"] == ref["mode"]


@pytest.mark.parametrize("name", ["fig5", "fig4"])
def test_libcosim_runs_the_exported_ssp_like_our_jacobi(name, ssp):
    pytest.importorskip("libcosimpy")
    df = run_libcosim(ssp[name], STEP, STOP[name])
    assert len(df) == round(STOP[name] / STEP)
    check(metrics_of(df, C2(name)), ours(name), rel=1e-9)


@pytest.mark.parametrize("name", ["fig5", "fig4"])
def test_ecospy_runs_the_exported_ssp_like_our_jacobi(name, ssp, tmp_path):
    pytest.importorskip("ecospy")
    df = run_ecospy(ssp[name], STEP, STOP[name], tmp_path, system_outputs(plain(name)))
    check(metrics_of(df, C2(name)), ours(name))


def test_ecos_command_line_host_runs_our_pythonfmu_fmus_with_libpython_preloaded(ssp, tmp_path):
    pytest.importorskip("ecospy")
    libpython_path()
    df = run_ecos_cli(ssp["fig5"], STEP, STOP["fig5"], tmp_path / "cli", system_outputs(plain("fig5")))
    assert df["time"].iloc[-1] == pytest.approx(STOP["fig5"])
    check(metrics_of(df, C2("fig5")), ours("fig5"))


def test_holding_values_over_the_step_costs_accuracy_against_our_recommended_coupling(reference):
    """What the engines' plain coupling does to Fig. 5 at 1 ms: compared with the monolithic reference, the
    recommended coupling (Gauss-Seidel, averaged force) is within 0.1 % and the plain one within 0.5 %, with the
    plain one visibly worse (the numbers are in the README)."""
    *_, ref = reference("fig5")
    good = run_system(apply_overrides(find_system("fig5"), stop_time=STOP["fig5"])).metrics()
    bad = ours("fig5")
    err_good = abs(good["peak_contact_force"] - ref["peak_contact_force"]) / ref["peak_contact_force"]
    err_bad = abs(bad["peak_contact_force"] - ref["peak_contact_force"]) / ref["peak_contact_force"]
    assert err_good < 1e-3 and err_bad < 5e-3 and err_bad > 2 * err_good
