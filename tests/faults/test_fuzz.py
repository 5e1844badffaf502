"""Fuzzing the loaders (issue 17 item 1): generated and mutated modelDescription.xml files, FMU archives, system
TOML tables and text, scenario event tables, SSP files, ``--points`` CSVs and ``--grid`` items
(tests/faults/fuzz_cases.py).

The promise, for every case: the loader returns, or raises one of our error types
(eecosim.engine.errors.CosimError; the studies' SweepError is one) with a message naming the file; never another
exception, a hang or a leftover temporary folder. A few hundred cases here (``EECOSIM_TEST_VOLUME``, tests/volume.py,
or its old name ``FUZZ_EXAMPLES`` scales them); benchmarks/fuzz.py runs the same generators 10,000 times per kind.
The regression tests at the end pin down the failures the fuzzing found.
"""

from __future__ import annotations

import re
import tempfile
import zipfile

import pytest
from hypothesis import HealthCheck, given, settings

from tests.faults import fuzz_cases as fc
from tests.volume import examples


EXAMPLES = {"xml": 120, "archive": 120, "toml": 100, "toml_text": 100, "events": 100, "ssp": 100, "points": 100,
            "grid": 100}


@pytest.fixture(scope="session")
def seeds(fault_fmu, tmp_path_factory) -> fc.Seeds:
    fmus = [fault_fmu("counter")]
    try:
        from eecosim.fmus.native.build import ensure_native_fmus

        native = ensure_native_fmus()
        fmus += [native[k] for k in ("Robot_native_fmi2", "BistableEndEffector_native_fmi3") if k in native]
    except Exception:  # pragma: no cover - no C compiler: the pythonfmu FMU alone
        pass
    return fc.make_seeds(fmus, tmp_path_factory.mktemp("fuzz_seeds"))


@pytest.fixture(scope="module")
def fuzz_tmp(tmp_path_factory):
    """A private system temporary folder for the whole fuzz module (leftovers are looked for in it)."""
    d = tmp_path_factory.mktemp("fuzz_systmp")
    old = tempfile.tempdir
    tempfile.tempdir = str(d)
    yield d
    tempfile.tempdir = old


def _fuzz(kind):
    strategy, _ = fc.KINDS[kind]

    @settings(max_examples=examples(EXAMPLES[kind]), deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=strategy)
    def test(case, seeds, fuzz_tmp):
        fc.run_case(kind, case, seeds, fuzz_tmp)

    test.__name__ = f"test_fuzz_{kind}"
    test.__doc__ = f"Generated {kind} cases load or raise our errors naming the file."
    return test


test_fuzz_xml = _fuzz("xml")
test_fuzz_archive = _fuzz("archive")
test_fuzz_toml = _fuzz("toml")
test_fuzz_toml_text = _fuzz("toml_text")
test_fuzz_events = _fuzz("events")
test_fuzz_ssp = _fuzz("ssp")
test_fuzz_points = _fuzz("points")
test_fuzz_grid = _fuzz("grid")


def test_unmutated_seeds_load(seeds, fuzz_tmp):
    """The seeds themselves load: the fuzzing starts from valid inputs."""
    from eecosim.engine.errors import CosimError

    for kind, case in (("xml", (0, [("text", 0, "")], "zip")), ("toml", ("mutate", [("del", "foo")])),
                       ("events", [{"time": 0.5, "set": {"robot.V_c": 0.04}}]), ("ssp", ("ssd", [], [], None, None)),
                       ("points", (["V_c", "DT"], [["0.1", "0.016"]], "utf-8", ","))):
        result = fc.run_case(kind, case, seeds, fuzz_tmp)
        assert not isinstance(result, CosimError), (kind, result)


def test_a_foreign_exception_breaks_the_promise(tmp_path):
    """The checker itself: a KeyError is a broken promise, a CosimError without the file name too."""
    from eecosim.engine.errors import ConfigError

    with pytest.raises(fc.Broken, match="KeyError"):
        fc.expect(lambda: {}["x"], ["f.toml"], "demo")
    with pytest.raises(fc.Broken, match="does not name the file"):
        fc.expect(lambda: (_ for _ in ()).throw(ConfigError("bad")), ["f.toml"], "demo")
    assert isinstance(fc.expect(lambda: (_ for _ in ()).throw(ConfigError("f.toml: bad")), ["f.toml"], "d"),
                      ConfigError)


# ---------------------------------------------------------------------------------- regressions found by fuzzing

def test_regression_toml_file_not_utf8(tmp_path):
    """load_toml of a UTF-16 or Latin-1 file raised UnicodeDecodeError (fuzz: toml_text, encoding/flip)."""
    from eecosim.engine.errors import SystemFileError
    from eecosim.engine.formats.toml import load_toml

    text = (fc.ROOT / "harness" / "systems" / "fig5.toml").read_text()
    for name, data in (("utf16.toml", text.encode("utf-16")), ("latin1.toml", text.replace("fig5", "fig5é").encode("latin-1"))):
        p = tmp_path / name
        p.write_bytes(data)
        with pytest.raises(SystemFileError, match=rf"{name}: not UTF-8 text .*line \d+"):
            load_toml(p)


@pytest.mark.parametrize("change", [
    {"components": [1, 2]}, {"connections": {"a": 1}}, {"record": ["x"]}, {"record": {"variables": 1.45}},
    {"system": {"step": 1e-3, "stop_time": 1.45, "adaptive": {"watch": "ee.sensor"}}},
])
def test_regression_system_tables_of_the_wrong_type(change):
    """A table given as an array (or a number for an array) raised AttributeError/TypeError (fuzz: toml)."""
    import tomllib

    from eecosim.engine.errors import SystemFileError
    from eecosim.engine.formats.toml import system_from_dict

    data = tomllib.loads((fc.ROOT / "harness" / "systems" / "fig5.toml").read_text())
    data.update(change)
    with pytest.raises(SystemFileError, match="(?s)fuzz.toml: .*(must be|needs)"):
        system_from_dict(data, "fuzz.toml")
    with pytest.raises(SystemFileError, match="must be a table"):
        system_from_dict([1, 2], "fuzz.toml")


def test_regression_huge_durations_are_step_size_errors(seeds, tmp_path):
    """step = 1e300 s overflowed the tick conversion (OverflowError, fuzz: ssp with step=1e300)."""
    from eecosim.engine.errors import StepSizeError
    from eecosim.engine.formats.ssp import load_ssp
    from eecosim.engine.time import to_ticks

    with pytest.raises(StepSizeError, match="step = 1e\\+300 s is longer than"):
        to_ticks(1e300, "step")
    ssd = tmp_path / "huge.ssd"
    ssd.write_bytes(seeds.ssd)
    with pytest.raises(StepSizeError, match="huge.ssd"):
        load_ssp(ssd, step=1e300)


def test_regression_step_hint_for_a_long_run_is_fast():
    """The 'steps that would divide' hint factorised the tick count by unbounded trial division: seconds for a
    stop time near 1e9 s, minutes for a tick count with a large prime factor (found reading the overflow)."""
    import time

    from eecosim.engine.errors import StepSizeError
    from eecosim.engine.system import Component, System
    from eecosim.engine.time import divisors_hint

    t0 = time.process_time()                       # CPU time: the work, whatever else the machine runs
    divisors_hint(1000000000000000003, 7)          # a prime near 1e18: 5e8 trial divisions before
    system = System("long", [Component("a", "a.fmu")], [], step=0.0007, stop_time=987654321.987)
    with pytest.raises(StepSizeError, match="does not divide"):
        system.validate()
    assert time.process_time() - t0 < 2.0


def test_regression_points_cell_over_the_csv_field_limit(tmp_path):
    """A cell longer than 128 KiB raised _csv.Error (fuzz: points)."""
    from eecosim.studies.errors import SweepError
    from eecosim.studies.grid import points_from_csv

    p = tmp_path / "points.csv"
    p.write_text("V_c,DT\n0.1," + "9" * 200_000 + "\n")
    with pytest.raises(SweepError, match="points.csv cannot be read as CSV: field larger"):
        points_from_csv(p)


def test_regression_zip_asking_for_an_unknown_version(seeds, tmp_path):
    """A flipped 'version needed' byte in the central directory raised NotImplementedError from zipfile
    (fuzz: archive)."""
    from eecosim.engine.errors import FmuLoadError
    from eecosim.engine.loader import check_archive, preflight_fmu, read_description

    data = bytearray(seeds.fmus[0].read_bytes())
    cd = bytes(data).rfind(b"PK\x01\x02")
    data[cd + 6:cd + 8] = (86).to_bytes(2, "little")     # version needed to extract: 8.6
    p = tmp_path / "version.fmu"
    p.write_bytes(bytes(data))
    for call in (check_archive, read_description, preflight_fmu):
        with pytest.raises(FmuLoadError, match="version.fmu is not a readable ZIP archive.*zip file version 8.6"):
            call(p)


def test_regression_grid_with_a_huge_count():
    """``V_c=0:1:99999999999999999999`` built the list of values: MemoryError (or minutes) instead of a SweepError
    (fuzz: grid); the product of several items is capped the same way."""
    from eecosim.studies.errors import SweepError
    from eecosim.studies.grid import MAX_POINTS, parse_grid

    with pytest.raises(SweepError, match="count 99999999999999999999 is more than the 1000000 points"):
        parse_grid(["V_c=0:1:99999999999999999999"])
    with pytest.raises(SweepError, match="has 1000000000 or more points, more than the 1000000 allowed"):
        parse_grid(["V_c=0:1:1000", "m_t=0:1:1000", "mu=0:1:1000", "DT=0.01,0.02"])
    with pytest.raises(SweepError, match="too wide"):
        parse_grid(["V_c=-1e308:1e308:3"])
    assert len(parse_grid([f"V_c=0:1:{MAX_POINTS}"])["V_c"]) == MAX_POINTS


def test_regression_entry_claiming_lzma_compression(seeds, tmp_path):
    """An entry whose central directory record says LZMA (method 14) over deflated data raised LZMAError from
    the decompressor (fuzz: archive, 10,000 cases)."""
    from eecosim.engine.errors import FmuLoadError
    from eecosim.engine.loader import extract_fmu, verify_crc

    p = tmp_path / "lzma.fmu"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("modelDescription.xml", seeds.xmls[0])
        zf.writestr("resources/data.bin", b"\x09\x14\x05\x00" + b"\xff" * 5 + b"\x00" * 32)  # bad LZMA props
    data = bytearray(p.read_bytes())
    for sig, off in ((b"PK\x01\x02", 10), (b"PK\x03\x04", 8)):     # method 14 (LZMA) in both headers
        at = bytes(data).rfind(sig)
        data[at + off:at + off + 2] = (14).to_bytes(2, "little")
    p.write_bytes(bytes(data))
    for call in (lambda: extract_fmu(p, str(tmp_path)), lambda: verify_crc(p)):
        with pytest.raises(FmuLoadError, match=r"lzma.fmu: entry .* is corrupt or truncated .*LZMAError"):
            call()
    assert not list(tmp_path.glob("eecosim-fmu-*"))


@pytest.mark.parametrize("key", ["step", "stop_time", "start_time"])
def test_regression_integers_too_large_for_a_float(tmp_path, key):
    """``stop_time = 999...9`` (300 digits; TOML integers have no size limit in tomllib) raised OverflowError in
    math.isfinite (fuzz: toml_text, 10,000 cases); a parameter that large is refused too."""
    from eecosim.engine.errors import StepSizeError, SystemFileError
    from eecosim.engine.formats.toml import load_toml

    text = (fc.ROOT / "harness" / "systems" / "fig5.toml").read_text()
    p = tmp_path / "big.toml"
    p.write_text(re.sub(rf"^{key} = .*$", f"{key} = {'9' * 300}", text, flags=re.M))
    with pytest.raises(StepSizeError, match=rf"big.toml: .*{key} = 999999999999\.\.\. \(300 digits\) s is longer"):
        load_toml(p)
    p.write_text(text.replace("V_c = 0.05", "V_c = " + "9" * 30))
    with pytest.raises(SystemFileError, match=r"parameter V_c = 999999999999\.\.\. \(30 digits\) is too large"):
        load_toml(p)


def test_a_hang_is_cpu_time_not_wall_time():
    """The fuzz cases' hang detection (fuzz_cases._deadline) counts the case's CPU time: a case that waits for
    longer than the limit is no hang (a loaded machine makes a case wait), one that computes past it is, and
    one blocked past the wall-clock backstop is too."""
    import time

    with pytest.raises(fc._Hang, match="cpu"):
        with fc._deadline(0.2, 60.0):
            while True:
                pass
    with fc._deadline(0.2, 60.0):
        time.sleep(0.5)                             # 0.5 s of wall time, no CPU time: not a hang
    with pytest.raises(fc._Hang, match="wall"):
        with fc._deadline(60.0, 0.3):
            time.sleep(5)
