"""eecosim.engine.loader.preflight_fmu: every check that does not need the binary loaded, from the archive alone, for
sweeps to run before the first run starts (items 1-17 of docs/faults.md §8 where they apply; a lint of
PythonFMU do_step methods). Nothing is extracted or loaded."""

from __future__ import annotations

import json
import re

import pytest

from eecosim.engine import loader
from eecosim.engine.loader import preflight_fmu






def test_preflight_reports_what_run_metadata_needs_without_extracting_or_loading(fault_fmu, systmp, no_loading,
                                                                                 monkeypatch):
    fmu = fault_fmu("counter")
    monkeypatch.setattr(loader.archive, "extract_fmu", lambda *a, **k: pytest.fail("preflight must not extract"))
    info = preflight_fmu(fmu)
    assert no_loading == [] and list(systmp.iterdir()) == []
    assert (info.fmi_version, info.fmi_major, info.interface, info.model_identifier) == \
        ("2.0", 2, "CoSimulation", "Counter")
    assert info.binary == "binaries/linux64/Counter.so" and info.platforms == ["linux64", "win64"]
    assert info.pythonfmu == "0.7.0" and info.slave_module == "counter" and list(info.python_packages) == ["counter"]
    assert info.bundle is None and info.bundle_hash is None       # a fixture, not one of our bundled FMUs
    import hashlib

    assert info.sha256 == hashlib.sha256(fmu.read_bytes()).hexdigest() and info.size == fmu.stat().st_size
    d = info.to_dict()
    assert "model_description" not in d and json.loads(json.dumps(d))["sha256"] == info.sha256
    assert info.model_description.coSimulation.modelIdentifier == "Counter"


def test_preflight_of_our_fmus_is_clean():
    from eecosim.fmus.build import ensure_fmus

    for name, path in ensure_fmus().items():
        info = preflight_fmu(path)
        assert info.warnings == [], (name, info.warnings)
        assert info.bundle == f"eecosim_{name}_{info.bundle_hash}" and info.manifest["file"] == path.name
        assert list(info.python_packages) == sorted([info.bundle, info.slave_module])


def test_preflight_lint_warns_about_do_step_returning_none(fault_fmu):
    warnings = [w for w in preflight_fmu(fault_fmu("load_lint")).warnings if "do_step" in w]
    # (lines of the file in the FMU: eecosim.fmus.build.build_script puts one line on top of the script)
    assert any(re.search(r"resources/load_lint.py line 16: LoadLint.do_step returns None \(line 18\)", w)
               and "return True" in w for w in warnings)
    assert any("LoadLint.do_step can end without a return statement" in w for w in warnings)
    assert not [w for w in preflight_fmu(fault_fmu("counter")).warnings if "do_step" in w]


def test_the_lint_of_a_module_follows_its_source_not_its_name(tmp_path):
    """The lint remembers a module by name and source: the same name with another source is linted anew."""
    import zipfile

    from eecosim.engine.loader.packages import _lint_pythonfmu

    def lint(body):
        path = tmp_path / "lint.zip"
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("resources/slave.py", f"class S:\n    def do_step(self, t, h):\n        {body}\n")
        with zipfile.ZipFile(path) as z:
            return _lint_pythonfmu(z, z.namelist())

    for _ in range(2):
        assert lint("return True") == []
        warned = lint("return None")
        assert len(warned) == 1 and warned[0].startswith("resources/slave.py line 2: S.do_step returns None (line 3)")


@pytest.mark.parametrize("body, falls", [
    ("return True", False),
    ("if x:\n        return True", True),
    ("if x:\n        return True\n    else:\n        return False", False),
    ("try:\n        return True\n    except Exception:\n        pass", True),
    ("try:\n        return True\n    except Exception:\n        return False", False),
    ("try:\n        y = 1\n    finally:\n        return True", False),
    ("while True:\n        return True", False),
    ("while True:\n        break", True),
    ("for i in x:\n        return True", True),
    ("raise RuntimeError()", False),
])
def test_fall_through_analysis(body, falls):
    import ast

    fn = ast.parse(f"def do_step(self, x):\n    {body}\n").body[0]
    assert loader.packages._falls_through(fn.body) is falls


def test_preflight_crc_check_can_be_skipped(fault_fmu, tmp_path):
    import struct
    import zipfile

    fmu = fault_fmu("counter")
    bad = tmp_path / "crc.fmu"
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(bad, "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info))
    data = bytearray(bad.read_bytes())
    info = zipfile.ZipFile(bad).getinfo("resources/pythonfmu/enums.py")
    nlen, xlen = struct.unpack_from("<HH", data, info.header_offset + 26)
    data[info.header_offset + 30 + nlen + xlen + 5] ^= 0xFF
    bad.write_bytes(bytes(data))
    with pytest.raises(loader.FmuLoadError, match="entry 'resources/pythonfmu/enums.py' is corrupt"):
        preflight_fmu(bad)
    assert preflight_fmu(bad, crc=False).binary == "binaries/linux64/Counter.so"


def test_preflight_and_load_compute_the_same_package_digests(fault_fmu, tmp_path):
    """The clash guard compares digests from the zip listing (preflight) with digests from extracted folders
    (check_binary): they must agree."""
    from eecosim.fmus.build import ensure_fmus

    for fmu in [fault_fmu("counter"), *ensure_fmus().values()]:
        d = loader.extract_fmu(fmu, str(tmp_path))
        assert preflight_fmu(fmu).python_packages == loader.python_packages(d) != {}
