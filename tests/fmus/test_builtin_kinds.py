"""builtin:NAME names either kind of FMU; studies run the native ones where they can be built, with the same numbers.

fmus/builtin.py: ``builtin:Robot`` is the native FMI 2.0 FMU where a C compiler is found (``EECOSIM_FMUS``
chooses), ``Robot_pythonfmu`` / ``Robot_native_fmi2`` / ``Robot_native_fmi3`` name one kind; without a compiler
``eecosim build-fmus`` says so and the pythonfmu FMUs stand in.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from eecosim.fmus import builtin
from eecosim.fmus.native import build as native_build
from eecosim.engine import builtins
from eecosim.engine.run import apply_overrides
from eecosim.paper.collision import run_collision
from eecosim.engine.formats.toml import dump_toml
from eecosim.paper.systems import scenario_system

MODELS = ("BistableEndEffector", "RigidEndEffector", "Robot", "BistableEndEffectorIfm", "RobotIfm",
          "RigidEndEffectorIfm", "RobotArm")


def test_every_kind_has_a_name(monkeypatch):
    monkeypatch.setenv("EECOSIM_FMUS", "native")
    fmus = builtin.builtin_fmus()
    for m in MODELS:
        assert fmus[m] == fmus[f"{m}_native_fmi2"] and fmus[m].name == f"{m}_native_fmi2.fmu"
        assert fmus[f"{m}_pythonfmu"].name == f"{m}.fmu"
        assert fmus[f"{m}_native_fmi3"].name == f"{m}_native_fmi3.fmu"
        assert all(fmus[k].is_file() for k in (m, f"{m}_pythonfmu", f"{m}_native_fmi3"))
    assert builtins.resolve("Robot") == fmus["Robot"]          # the engine's resolver finds the project's names
    monkeypatch.setenv("EECOSIM_FMUS", "pythonfmu")
    assert builtin.builtin_fmus()["Robot"].name == "Robot.fmu"
    monkeypatch.setenv("EECOSIM_FMUS", "fortran")
    with pytest.raises(ValueError, match="EECOSIM_FMUS='fortran': expected one of native, pythonfmu"):
        builtin.builtin_fmus()


def test_without_a_c_compiler_the_pythonfmu_fmus_stand_in(monkeypatch, capsys, tmp_path):
    def no_compiler():
        raise native_build.BuildError("no C compiler found ($CC, cc, gcc, clang): install one")

    monkeypatch.delenv("EECOSIM_FMUS", raising=False)
    monkeypatch.setattr(native_build, "c_compiler", no_compiler)
    assert builtin.preferred_kind() == "pythonfmu"
    fmus = builtin.builtin_fmus()
    assert fmus["Robot"].name == "Robot.fmu" and "Robot_native_fmi2" not in fmus
    assert builtin.main(["--out-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "note: native FMUs not built: no C compiler found" in out
    assert "the pythonfmu FMUs" in out and not (tmp_path / "native").exists()


def _columns(kind: str, name: str, stop: float, monkeypatch):
    monkeypatch.setenv("EECOSIM_FMUS", kind)
    return run_collision(apply_overrides(scenario_system(name), stop_time=stop))   # the builtin FMUs, averaged


@pytest.mark.parametrize("name, stop", [("fig5", 1.2), ("fig6", 1.3)])
def test_the_master_gives_the_same_numbers_with_either_kind(name, stop, monkeypatch):
    """Every recorded output at every communication point, and every metric, bit for bit."""
    py = _columns("pythonfmu", name, stop, monkeypatch)
    nat = _columns("native", name, stop, monkeypatch)
    assert py.meta["fmus"]["ee"]["path"].endswith("BistableEndEffector.fmu")
    assert nat.meta["fmus"]["ee"]["path"].endswith("BistableEndEffector_native_fmi2.fmu")
    a, b = py.to_pandas(), nat.to_pandas()
    assert list(a.columns) == list(b.columns) and len(a) == len(b) > 1000
    for col in a.columns:
        assert a[col].to_numpy().tobytes() == b[col].to_numpy().tobytes(), col
    assert py.metrics() == nat.metrics()
    assert py.metrics()["n_onsets"] >= 1     # the stretch holds the collision


def test_eecosim_run_prints_the_same_metrics_with_either_kind(tmp_path):
    out = {}
    plain = tmp_path / "fig5_averaged.toml"     # the builtin FMUs with the averaged coupling (fig5.toml: interface)
    plain.write_text(dump_toml(scenario_system("fig5")))
    for kind in ("pythonfmu", "native"):
        env = {**__import__("os").environ, "EECOSIM_FMUS": kind}
        r = subprocess.run([sys.executable, "-m", "eecosim.cli", "run", str(plain), "--json"], capture_output=True,
                           text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        out[kind] = json.loads(r.stdout)
    assert out["native"] == out["pythonfmu"]
    assert out["native"]["mode"] == 1 and out["native"]["n_onsets"] == 3   # Fig. 5: working mode 1, three onsets


def test_eecosim_run_fig5_with_the_interface_coupling_is_the_same_with_either_kind():
    """fig5.toml (builtin:RobotIfm, builtin:BistableEndEffectorIfm, coupling = "interface") at the 12 ms step:
    the native interface-model FMUs print the pythonfmu ones' metrics, and run as the native FMI 2.0 FMUs."""
    out = {}
    for kind in ("pythonfmu", "native"):
        env = {**__import__("os").environ, "EECOSIM_FMUS": kind}
        r = subprocess.run([sys.executable, "-m", "eecosim.cli", "run", "fig5", "--step", "0.012", "--stop", "1.452",
                            "--json"],
                           capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        out[kind] = json.loads(r.stdout)
    assert out["native"] == out["pythonfmu"]
    assert out["native"]["mode"] == 1


def test_the_interface_system_runs_the_native_ifm_fmus_with_the_same_numbers(monkeypatch):
    """builtin:RobotIfm / builtin:BistableEndEffectorIfm resolve to the native FMI 2.0 FMUs with EECOSIM_FMUS=native
    (and where a C compiler is, by default); the master's run with them is the pythonfmu run, bit for bit."""
    runs = {}
    for kind in ("pythonfmu", "native"):
        monkeypatch.setenv("EECOSIM_FMUS", kind)
        runs[kind] = run_collision(apply_overrides(scenario_system("fig5", step=0.012, coupling="interface"),
                                                stop_time=1.2))
    assert runs["pythonfmu"].meta["fmus"]["ee"]["path"].endswith("BistableEndEffectorIfm.fmu")
    assert runs["native"].meta["fmus"]["ee"]["path"].endswith("BistableEndEffectorIfm_native_fmi2.fmu")
    assert runs["native"].meta["fmus"]["robot"]["path"].endswith("RobotIfm_native_fmi2.fmu")
    assert runs["native"].meta["interface"][0]["used"]
    a, b = runs["pythonfmu"].to_pandas(), runs["native"].to_pandas()
    assert list(a.columns) == list(b.columns) and len(a) == len(b) > 90
    for col in a.columns:
        assert a[col].to_numpy().tobytes() == b[col].to_numpy().tobytes(), col
    assert runs["native"].metrics()["n_onsets"] >= 1
    monkeypatch.delenv("EECOSIM_FMUS")
    if builtin.native_available() is None:
        assert builtin.builtin_fmus()["RobotIfm"].name == "RobotIfm_native_fmi2.fmu"


def test_eecosim_build_fmus_takes_its_options(tmp_path):
    """--help names the options and a wrong one is exit 2. What ``--out-dir`` builds there (every FMU of both kinds,
    whole, matching its manifest) is tests/faults/test_concurrency.py's two forced builds into one folder."""
    cli = [sys.executable, "-m", "eecosim.cli", "build-fmus"]
    r = subprocess.run(cli + ["--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--out-dir" in r.stdout and "--force" in r.stdout
    r = subprocess.run(cli + ["--out-dir", str(tmp_path), "--bogus"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unrecognized arguments: --bogus" in r.stderr
    assert not list(tmp_path.iterdir())     # refused before anything was built


def test_the_dependency_note_blames_pythonfmu_only_for_its_own_fmus(monkeypatch):
    notes = {}
    for kind in ("pythonfmu", "native"):
        monkeypatch.setenv("EECOSIM_FMUS", kind)
        notes[kind] = " ".join(run_collision(apply_overrides(scenario_system("fig5"), stop_time=0.01)).meta["notes"])
        assert "declare no ModelStructure dependencies" in notes[kind]
    assert "(pythonfmu writes none)" in notes["pythonfmu"]
    assert "pythonfmu" not in notes["native"]


@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
@pytest.mark.parametrize("setting, message", [
    ("ee.k_b=-1", "parameter k_b must be > 0 [N/m], got -1.0"),
    # a transient body region with no mass
    ("ee.m_o=0", "parameter m_o must be > 0 [kg], got 0.0")])
def test_a_parameter_the_fmu_refuses_is_bad_input_exit_2(kind, setting, message):
    """--set ee.k_b=-1: the FMU refuses it (native: at fmi2ExitInitializationMode; pythonfmu: logged there,
    reported by its first step); either way a configuration error, exit code 2, naming the parameter."""
    env = {**__import__("os").environ, "EECOSIM_FMUS": kind}
    r = subprocess.run([sys.executable, "-m", "eecosim.cli", "run", "fig5", "--set", setting, "--stop", "0.1"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 2, r.stderr
    assert "ParameterRejected: the FMU refused its parameters" in r.stderr
    assert message in r.stderr
