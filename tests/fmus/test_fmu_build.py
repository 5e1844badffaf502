"""The build: valid, self-describing, self-contained FMUs with a manifest; rebuilt only when stale."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import zipfile
from xml.etree import ElementTree

import pytest
from tests.validation import validate_fmu

from eecosim.fmus.build import FMUS, build_all, ensure_fmus, source_hash

EE_PARAMS = {"N", "k_b", "L0", "H", "C1", "C2", "m_t", "k_c", "e_c", "k_be", "e_be", "k_fe", "c_fe", "mu", "v0",
             "x_o", "s_sensor"}
CONTRACT = {
    "BistableEndEffector": {
        "parameter": EE_PARAMS | {"h_max", "obstacle", "k_o", "c_o", "m_o"},
        "input": {"x_r", "v_r", "a_r"},
        "output": {"F_robot", "F_robot_avg", "F_contact", "sensor", "t_sensor", "x_t", "v_t", "a_t", "x", "delta",
                   "F_contact_max", "F_robot_max", "F_robot_min", "v_t_min", "a_t_min", "a_t_max", "n_onsets",
                   "t_contact", "t_backstop", "x_obstacle", "v_obstacle"},
    },
    "RigidEndEffector": {
        "parameter": {"k_c", "e_c", "x_o", "F_threshold", "h_max", "obstacle", "k_o", "c_o", "m_o"},
        "input": {"x_r", "v_r", "a_r"},
        "output": {"F_robot", "F_robot_avg", "F_contact", "sensor", "t_sensor", "delta", "F_contact_max",
                   "F_robot_max", "n_onsets", "t_contact", "x_obstacle", "v_obstacle"},
    },
    "Robot": {
        "parameter": {"m_r", "k_r", "c_r", "m_t", "a_c", "d_c", "V_c", "DT", "reading", "T_scan", "scan_phase",
                      "h_max", "m_m", "k_g", "c_g"},
        "input": {"F_robot", "sensor", "t_sensor"},
        "output": {"x_r", "v_r", "a_r", "x_c", "v_c", "braking", "t_detect", "t_react", "t_standstill"},
    },
}
# the interface-model FMUs (fmus/interface_fmus.py): the parents' variables plus the ifm_* ones
_IFM_ROBOT = {"ifm_m", "ifm_k", "ifm_c", "ifm_x_c", "ifm_v_c", "ifm_a_c", "ifm_t_next", "ifm_a_next"}
_IFM_EE = {"ifm_dx", "ifm_dv", "ifm_valid"}


def _n_state(N):
    """The n-state contract's variables for models of up to N states (0-based indices): the robot's, the
    end-effector's."""
    return ({"ifm_n"} | {f"ifm_A_{i}_{j}" for i in range(N) for j in range(N)} |
            {f"ifm_B_{i}_{j}" for i in range(N) for j in range(2)} | {f"ifm_b_{i}" for i in range(N)} |
            {f"ifm_z_{i}" for i in range(N)}), {f"ifm_dz_{i}" for i in range(N)}


# RobotIfm declares up to 6 states (its variables as before the contract grew); the end-effectors and RobotArm up to
# 14 (the 2n joint states of a 7-joint arm)
_R6, _E6 = _n_state(6)
CONTRACT["RobotIfm"] = {**CONTRACT["Robot"], "input": CONTRACT["Robot"]["input"] | _IFM_EE | _E6,
                        "output": CONTRACT["Robot"]["output"] | _IFM_ROBOT | _R6}
_R14, _E14 = _n_state(14)
_IFM_ROBOT |= _R14
_IFM_EE |= _E14
# the robot arm (fmus/robot_arm.py): Robot's contract, the arm's joints instead of m_r, k_r, c_r (and no two-mass)
_N = 7
CONTRACT["RobotArm"] = {
    "parameter": (CONTRACT["Robot"]["parameter"] - {"m_r", "k_r", "c_r", "m_m", "k_g", "c_g"}) | {"n"} |
    {f"M_{i}_{j}" for i in range(_N) for j in range(_N)} | {f"{s}_{i}" for s in ("K", "D", "J_u", "s") for i in range(_N)},
    "input": CONTRACT["Robot"]["input"] | _IFM_EE,
    "output": CONTRACT["Robot"]["output"] | {"m_u", "k_u", "c_u"} | _IFM_ROBOT}     # and RobotIfm's interface model
CONTRACT["BistableEndEffectorIfm"] = {**CONTRACT["BistableEndEffector"],
                                      "input": CONTRACT["BistableEndEffector"]["input"] | _IFM_ROBOT,
                                      "output": CONTRACT["BistableEndEffector"]["output"] | _IFM_EE}
for _ee in ("BistableEndEffector", "RigidEndEffector"):
    CONTRACT[_ee + "Ifm"] = {**CONTRACT[_ee], "input": CONTRACT[_ee]["input"] | _IFM_ROBOT,
                             "output": CONTRACT[_ee]["output"] | _IFM_EE}


@pytest.mark.parametrize("name", sorted(FMUS))
def test_validate_fmu_reports_no_problem(fmu_paths, name):
    assert validate_fmu(str(fmu_paths[name])) == []


@pytest.mark.parametrize("name", sorted(FMUS))
def test_variables_units_and_experiment_are_declared(fmu_paths, name):
    with zipfile.ZipFile(fmu_paths[name]) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"
    de = root.find("DefaultExperiment")
    assert float(de.get("stopTime")) > 0 and float(de.get("stepSize")) > 0
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    by_causality = {}
    for sv in root.find("ModelVariables"):
        by_causality.setdefault(sv.get("causality"), set()).add(sv.get("name"))
        assert sv.get("description"), sv.get("name")
        typ = next(iter(sv))
        assert typ.get("start") is not None, sv.get("name")
        if typ.tag == "Real":
            assert typ.get("unit") in units, sv.get("name")
        if sv.get("causality") == "output":
            assert sv.get("initial") == "exact"
        if sv.get("causality") == "input" and typ.tag != "Real":
            assert sv.get("variability") == "discrete"
    assert by_causality == CONTRACT[name]


def test_robot_and_end_effectors_connect_by_name(fmu_paths):
    """Every robot input is an output of each end-effector and the end-effectors' inputs are robot outputs."""
    for ee in ("BistableEndEffector", "RigidEndEffector"):
        assert CONTRACT["Robot"]["input"] <= CONTRACT[ee]["output"]
        assert CONTRACT[ee]["input"] <= CONTRACT["Robot"]["output"]


def test_manifest_describes_the_files(built):
    out, manifest = built
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk == manifest
    assert manifest["source_hash"] == source_hash()
    for name, e in manifest["fmus"].items():
        data = (out / e["file"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == e["sha256"]
        names = [v["name"] for v in e["variables"]]
        assert set(names) == set().union(*CONTRACT[name].values())
        assert [v["valueReference"] for v in e["variables"]] == list(range(len(names)))


def test_value_references_are_stable(built):
    """Registration order fixes the value references; harnesses still resolve by name, but a change must show."""
    _, manifest = built
    robot = [v["name"] for v in manifest["fmus"]["Robot"]["variables"]]
    assert robot == ["m_r", "k_r", "c_r", "a_c", "d_c", "V_c", "DT", "m_t", "reading", "T_scan", "scan_phase",
                     "h_max", "F_robot", "sensor", "t_sensor", "x_r", "v_r", "x_c", "v_c", "braking", "t_detect",
                     "t_react", "t_standstill", "a_r", "m_m", "k_g", "c_g"]


def test_rebuilds_only_when_stale(tmp_path):
    m1 = build_all(tmp_path)
    mtimes = {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.fmu")}
    m2 = build_all(tmp_path)
    assert m2 == m1
    assert {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.fmu")} == mtimes
    (tmp_path / "Robot.fmu").write_bytes(b"corrupt")           # a damaged file is stale
    paths = ensure_fmus(tmp_path)
    assert set(paths) == set(FMUS)
    assert hashlib.sha256(paths["Robot"].read_bytes()).hexdigest() == \
        json.loads((tmp_path / "manifest.json").read_text())["fmus"]["Robot"]["sha256"]


ALONE = r"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {'models', 'fmus', 'harness', 'numpy_is_fine_but_scipy', 'scipy'}:
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=0.2, output_interval=1e-3)
print(r.dtype.names[1], float(r[r.dtype.names[1]][-1]))
"""


@pytest.mark.parametrize("name", sorted(FMUS))
def test_each_fmu_runs_alone(fmu_paths, name, tmp_path):
    """In a fresh interpreter that cannot import this repository's packages, each FMU still simulates."""
    r = subprocess.run([sys.executable, "-c", ALONE, str(fmu_paths[name])], capture_output=True, text=True,
                       cwd=tmp_path, env={"PATH": "/usr/bin:/bin"}, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip()


def test_repeated_instantiation_in_one_process(fmu_paths):
    """pythonfmu 0.7 releases the entry module's dict once per instance; the build compensates (see build.py)."""
    from fmpy import simulate_fmu
    for _ in range(4):
        for name in FMUS:
            simulate_fmu(str(fmu_paths[name]), stop_time=1e-3, output_interval=1e-4)


def test_concurrent_builds_into_one_folder_are_serialised(tmp_path):
    """Sweep workers and test processes share fmus/build/: two processes building at once must both get valid
    FMUs (one builds, the other waits and finds them up to date)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from eecosim.fmus.build import _sha256

    root = Path(__file__).resolve().parents[2]
    out = tmp_path / "shared"
    code = f"from eecosim.fmus.build import ensure_fmus; print(sorted(ensure_fmus({str(out)!r})))"
    procs = [subprocess.Popen([sys.executable, "-c", code], cwd=root, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [r[1][-1500:] for r in results]
    manifest = json.loads((out / "manifest.json").read_text())
    for name, entry in manifest["fmus"].items():
        assert _sha256(out / entry["file"]) == entry["sha256"], name
    assert not list(out.glob(".*.part"))


def test_a_bundled_module_importing_outside_what_an_fmu_carries_is_refused():
    """The sources bundled into a pythonfmu FMU import only the standard library's pure modules, pythonfmu and the
    bundle itself (the rewritten ``eecosim.models`` / ``eecosim.fmus``); anything else is a build error naming the
    module and the file."""
    from eecosim.fmus import build

    ok = build._rewrite("import math\nfrom eecosim.models.params import P\nfrom . import stepping\n", build._ANY_BUNDLE)
    build._check_imports(ok, "fmus/ok.py", "eecosim_X_1")
    bad = build._rewrite("from eecosim.models import params\nimport numpy as np\n", build._ANY_BUNDLE)
    with pytest.raises(build.BuildError, match=r"^fmus/x\.py: import of 'numpy' cannot be bundled .*'eecosim_X_1'"):
        build._check_imports(bad, "fmus/x.py", "eecosim_X_1")
    with pytest.raises(build.BuildError, match="import of 'eecosim.engine'"):
        build._check_imports(build._rewrite("import eecosim.engine\n", build._ANY_BUNDLE), "fmus/y.py", "b")
