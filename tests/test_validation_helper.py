"""tests/validation.py's validate_fmu, with fmpy's name parser remembered, answers as fmpy's own: nothing for a
valid FMU, the same problems for an FMU with names the structured naming convention refuses, asked twice."""

from __future__ import annotations

import zipfile

from fmpy.validation import validate_fmu as fmpy_validate_fmu

from tests.validation import validate_fmu


def test_the_remembering_validation_reports_what_fmpy_reports(tmp_path):
    from eecosim.fmus.build import ensure_fmus

    good = ensure_fmus()["Robot"]
    bad = tmp_path / "Robot_bad_names.fmu"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(bad, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                text = data.decode()
                assert text.count('name="V_c"') == 1 and text.count('name="DT"') == 1
                data = text.replace('name="V_c"', 'name="1V_c"').replace('name="DT"', 'name="D T"').encode()
            dst.writestr(info, data)
    expected = fmpy_validate_fmu(str(bad))
    assert len([p for p in expected if "is not a legal variable name" in p]) == 2, expected
    for _ in range(2):   # the second time from what the first remembered
        assert validate_fmu(str(bad)) == expected
        assert validate_fmu(str(good)) == fmpy_validate_fmu(str(good)) == []
