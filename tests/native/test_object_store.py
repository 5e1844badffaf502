"""The store of compiled objects (fmus/native/build.py, compile_object): a build reuses what the same compiler
compiled from the same preprocessed source and flags, and recompiles what a change reaches."""

from __future__ import annotations

import pytest

from eecosim.fmus.native import build as nb


@pytest.fixture
def src(tmp_path, monkeypatch):
    try:
        nb.c_compiler()
    except nb.BuildError as exc:
        pytest.skip(str(exc))
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    d = tmp_path / "src"
    d.mkdir()
    (d / "k.h").write_text("#define K 2.0\n")
    (d / "f.c").write_text('#include "k.h"\ndouble f(double x) { return K * x; }\nstatic int unused;\n')
    return d


@pytest.fixture
def calls(monkeypatch):
    """The compilations that ran (not taken from the store)."""
    done: list = []
    real = nb._run_compiler
    monkeypatch.setattr(nb, "_run_compiler", lambda cmd, what: done.append(what) or real(cmd, what))
    return done


def _compile(src, out):
    return nb.compile_object(nb.c_compiler(), "linux64", src, "f.c", out)


def test_the_same_source_is_compiled_once_and_gives_the_same_bytes_and_warnings(src, tmp_path, monkeypatch, calls):
    w1 = _compile(src, tmp_path / "a.o")
    other = tmp_path / "other"            # another build folder: its path is not part of the key
    other.mkdir()
    for f in src.iterdir():
        (other / f.name).write_text(f.read_text())
    w2 = _compile(other, tmp_path / "b.o")
    assert len(calls) == 1
    assert (tmp_path / "a.o").read_bytes() == (tmp_path / "b.o").read_bytes()
    assert "unused" in w1 and w2 == w1     # the compiler's warnings come back with the stored object


def test_a_changed_header_or_cache_off_compiles_again(src, tmp_path, monkeypatch, calls):
    _compile(src, tmp_path / "a.o")
    (src / "k.h").write_text("#define K 3.0\n")      # reaches f.c only through its include
    _compile(src, tmp_path / "b.o")
    assert len(calls) == 2 and (tmp_path / "a.o").read_bytes() != (tmp_path / "b.o").read_bytes()
    monkeypatch.setenv("EECOSIM_CACHE_DIR", "off")
    _compile(src, tmp_path / "c.o")
    assert len(calls) == 3 and (tmp_path / "c.o").read_bytes() == (tmp_path / "b.o").read_bytes()


def test_a_source_that_does_not_compile_is_the_compilers_error(src, tmp_path, monkeypatch):
    (src / "f.c").write_text("double f(double x) { return x +; }\n")
    with pytest.raises(nb.BuildError, match="compiling f.c for linux64 failed"):
        _compile(src, tmp_path / "a.o")
