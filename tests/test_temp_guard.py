"""The suite leaves nothing in the temporary folder: tests/conftest.py runs the session with its own and fails the
session naming what a test left there (the fixture FMUs and Ecos's ``ecos_ssp_*`` folders once were)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

CONFTEST = Path(__file__).with_name("conftest.py")

LEAKY = '''
import tempfile, os

def test_clean(tmp_path):
    (tmp_path / "x").write_text("in pytest's own folder: fine")

def test_leaky():
    fd, _ = tempfile.mkstemp(prefix="leak_", suffix=".fmu")
    os.close(fd)
    os.mkdir(os.path.join(os.environ["TMPDIR"], "ecos_ssp_1234"))  # as a subprocess (Ecos) would
'''


def _run(tmp_path, body):
    proj = tmp_path / "proj"
    proj.mkdir()
    shutil.copy(CONFTEST, proj / "conftest.py")
    (proj / "test_it.py").write_text(body)
    systmp = tmp_path / "systmp"
    systmp.mkdir()
    env = {**os.environ, "TMPDIR": str(systmp)}
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(proj)], cwd=proj,
                       env=env, capture_output=True, text=True, timeout=300)
    return r, systmp


def test_a_test_that_leaves_files_in_the_temp_folder_fails_the_session(tmp_path):
    r, systmp = _run(tmp_path, LEAKY)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "2 passed" in r.stdout
    assert "the tests left in the temporary folder" in r.stdout
    assert "leak_" in r.stdout and "ecos_ssp_1234 (made by test_it.py::test_leaky)" in r.stdout
    # the session's own folder is gone; only pytest's tmp_path folders are in the real one
    assert [p.name for p in systmp.iterdir()] == [n for n in os.listdir(systmp) if n.startswith("pytest-of-")]


def test_a_clean_session_passes(tmp_path):
    r, systmp = _run(tmp_path, LEAKY.split("def test_leaky")[0])
    assert r.returncode == 0, r.stdout + r.stderr
    assert "left in the temporary folder" not in r.stdout
    assert all(n.startswith("pytest-of-") for n in os.listdir(systmp))
