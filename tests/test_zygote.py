"""tests/zygote.py: a child forked from the pre-imported interpreter sees what a fresh ``python -c`` / ``python -m``
would: argv, sys.path[0], __main__'s names, the environment, the working folder, the temporary folder, stdin, the
exit status, stdout and stderr; and a zygote refuses an environment it was not started with."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.zygote import Zygote

PROBE = r"""
import json, os, sys, tempfile
names = sorted(k for k in globals() if k not in ("json", "os", "sys", "tempfile"))
print(json.dumps({"argv": sys.argv, "path0": sys.path[0], "names": names, "cwd": os.getcwd(),
                  "probe": os.environ.get("ZYGOTE_PROBE"), "tmp": tempfile.gettempdir(),
                  "stdin": sys.stdin.read(), "name": __name__, "tty": sys.stdout.isatty()}))
print("to stderr", file=sys.stderr)
sys.exit(int(sys.argv[-1]))
"""


@pytest.fixture
def zyg(tmp_path):
    z = Zygote(dict(os.environ), tmp_path / "z", preload=("json",))
    yield z
    z.close()


def test_a_child_is_what_a_fresh_interpreter_is(zyg, tmp_path):
    work, tmp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    fresh = subprocess.run([sys.executable, "-c", PROBE, "a b", "3"], cwd=work, env=env, capture_output=True,
                           text=True, stdin=subprocess.DEVNULL)
    child = zyg.run(["a b", "3"], cwd=work, env=env, code=PROBE)
    assert (child.returncode, child.stdout, child.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
    assert child.returncode == 3 and str(tmp) in child.stdout and child.stderr == "to stderr\n"
    again = zyg.run(["0"], cwd=work, env=env, code=PROBE)   # the previous child left nothing behind
    assert again.returncode == 0 and '"argv": ["-c", "0"]' in again.stdout


def test_a_module_runs_as_with_dash_m(zyg, tmp_path):
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "probe_mod.py").write_text(PROBE)
    fresh = subprocess.run([sys.executable, "-m", "probe_mod", "1"], cwd=tmp_path / "work", capture_output=True,
                           text=True, stdin=subprocess.DEVNULL)
    child = zyg.run(["1"], cwd=tmp_path / "work", module="probe_mod")
    assert (child.returncode, child.stdout, child.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
    assert child.returncode == 1 and "probe_mod.py" in child.stdout


def test_another_environment_is_refused(zyg, tmp_path):
    with pytest.raises(ValueError, match="ZYGOTE_PROBE differ"):
        zyg.run(["0"], cwd=tmp_path, env={**os.environ, "ZYGOTE_PROBE": "x"}, code=PROBE)
    assert zyg.serves({**os.environ, "TMPDIR": str(tmp_path)})   # read when used, reset in the child


def test_a_preloaded_module_runs_with_dash_m_as_if_not_imported(tmp_path):
    """runpy warns of a module already in sys.modules: the child takes it out first, as a fresh one has it."""
    z = Zygote(dict(os.environ), tmp_path / "z", preload=("json.tool",))
    try:
        child = z.run([], cwd=tmp_path, module="json.tool")
    finally:
        z.close()
    fresh = subprocess.run([sys.executable, "-m", "json.tool"], cwd=tmp_path, capture_output=True, text=True,
                           stdin=subprocess.DEVNULL)
    assert (child.returncode, child.stdout, child.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
    assert "RuntimeWarning" not in child.stderr


def test_a_command_over_its_time_is_killed_as_subprocess_run_does(zyg, tmp_path):
    """The timeout is the caller's wait (as subprocess.run's); the child, stopped for good here (so it never
    ends however idle the machine), is killed and the zygote serves on."""
    with pytest.raises(subprocess.TimeoutExpired):
        zyg.run([], cwd=tmp_path, code="import os, signal\nos.kill(os.getpid(), signal.SIGSTOP)", timeout=2)
    assert zyg.run(["5"], cwd=tmp_path, code=PROBE).returncode == 5
