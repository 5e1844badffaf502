"""Set-up once per process (issue 25): FMU archives unpacked once into a shared content-addressed cache, the
descriptions, package versions and builtin resolution computed once and recomputed when their files change; the
runs give the same bits as before."""

from __future__ import annotations

import os
from importlib import metadata
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from eecosim.engine import results
from eecosim.engine.loader import cache
from eecosim.engine.run import run_system
from eecosim.engine.slaves import FmuSlave, file_sha256
from eecosim.paper.systems import find_system


def _native_fig5(stop=0.2):
    s = find_system("fig5")
    return replace(s, stop_time=stop, components=[replace(c, fmu=f"{c.fmu}_native_fmi2") for c in s.components])


@pytest.fixture
def cache_root(tmp_path, monkeypatch):
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "fmus"


def test_runs_share_one_unpacked_folder_and_give_the_same_bits(cache_root, monkeypatch):
    system = _native_fig5()
    # binaries loaded from another cache folder first: never lent to a run under this one (its folders are
    # that cache's, which may be gone)
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(cache_root.parent.parent / "another-cache"))
    run_system(system)
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(cache_root.parent))
    first = run_system(system)
    assert not any(f["reused"] for f in first.meta["fmus"].values())
    folders = sorted(p.name for p in cache_root.iterdir() if not p.name.startswith("."))
    shas = sorted(file_sha256(system.fmu_path(c)) for c in system.components)
    assert folders == shas                      # one folder per archive, named by its sha256
    calls = []
    monkeypatch.setattr(cache.archive, "safe_extract", lambda *a, **k: calls.append(a))
    second = run_system(system)
    assert calls == []                          # nothing extracted again
    assert first.frame.equals(second.frame)
    # the second run's instances were made in the binaries the first run loaded (fmi2FreeInstance, not unloaded)
    assert all(f["reused"] for f in second.meta["fmus"].values())
    monkeypatch.undo()
    monkeypatch.setenv("EECOSIM_CACHE_DIR", "off")
    off = run_system(system)
    assert not any(f["reused"] for f in off.meta["fmus"].values())
    assert off.frame.equals(first.frame)        # the same bits with private extraction, freshly loaded binaries


def test_a_pythonfmu_binary_is_not_kept_for_the_next_instance(cache_root):
    from eecosim.engine import builtins

    path = builtins.resolve("Robot_pythonfmu")
    a = FmuSlave(path, "a", cache=True)
    a.free()
    b = FmuSlave(path, "b", cache=True)         # its embedded interpreter's state must not carry over: loaded anew
    try:
        assert not a.reused and not b.reused
    finally:
        b.free()


def test_instances_of_a_pythonfmu_fmu_do_not_grow_sys_path(cache_root):
    """pythonfmu's binary puts its resources folder on sys.path at every instantiation: the copies are dropped, the
    first stays (ten instances one after the other add what the first added, once)."""
    from eecosim.engine import builtins

    path = builtins.resolve("Robot_pythonfmu")
    before = list(sys.path)
    added = None
    try:
        for k in range(10):
            s = FmuSlave(path, f"r{k}", cache=True)
            try:
                s.initialize(0.0, 1.0, {})
            finally:
                s.free()
            if added is None:
                added = [p for p in sys.path if p not in before]
                assert added, "the pythonfmu binary no longer adds its resources folder: this test tests nothing"
            assert len(sys.path) == len(set(sys.path)) and set(sys.path) == set(before) | set(added), sys.path
    finally:
        sys.path[:] = before


def test_a_second_live_instance_gets_a_private_folder(cache_root):
    path = _native_fig5().fmu_path(find_system("fig5").components[0])
    a = FmuSlave(path, "a", cache=True)
    b = FmuSlave(path, "b", cache=True)
    try:
        assert Path(a.unzipdir).parent == cache_root and Path(b.unzipdir).parent != cache_root
    finally:
        a.free()
        b.free()
    assert Path(a.unzipdir).is_dir() and not Path(b.unzipdir).exists()
    c = FmuSlave(path, "c", cache=True)         # the cached folder is free again
    assert c.unzipdir == a.unzipdir
    c.free()


def test_processes_extracting_at_once_end_with_one_complete_folder(tmp_path):
    path = _native_fig5().fmu_path(find_system("fig5").components[0])
    sha = file_sha256(path)
    code = ("import sys; from eecosim.engine.loader import cache; "
            f"d, shared = cache.unpacked({str(path)!r}, {sha!r}); print(d, shared)")
    env = dict(os.environ, EECOSIM_CACHE_DIR=str(tmp_path / "c"))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
             for _ in range(3)]
    outs = [p.communicate(timeout=120)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    root = tmp_path / "c" / "fmus"
    assert {o[0] for o in outs} == {str(root / sha)} and all(o[1] == "True" for o in outs)
    assert sorted(p.name for p in root.iterdir() if not p.name.endswith(".lock")) == [sha]   # no staging left
    assert (root / sha / "modelDescription.xml").is_file()


def test_package_versions_are_read_again_when_an_install_changes(tmp_path, monkeypatch):
    site = tmp_path / "site"
    (site / "fmpy-9.9.dist-info").mkdir(parents=True)
    (site / "fmpy-9.9.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: fmpy\nVersion: 9.9\n")
    real = results.package_versions()["fmpy"]
    monkeypatch.syspath_prepend(str(site))
    assert results.package_versions()["fmpy"] == "9.9"
    os.rename(site / "fmpy-9.9.dist-info", site / "fmpy-9.10.dist-info")   # what an upgrade does to the folder
    (site / "fmpy-9.10.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: fmpy\nVersion: 9.10\n")
    st = os.stat(site)
    os.utime(site, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))   # coarse clocks: the folder did change
    assert results.package_versions()["fmpy"] == "9.10"
    monkeypatch.undo()
    assert results.package_versions()["fmpy"] == real


def test_builtin_resolution_is_redone_when_a_source_changes(tmp_path, monkeypatch):
    from eecosim.fmus import builtin
    from eecosim.fmus.native import build as native_build

    src = tmp_path / "physics.c"
    src.write_text("/* v1 */")
    monkeypatch.setattr(native_build, "source_files_checked", lambda: [src])
    calls = []
    monkeypatch.setattr(builtin, "_builtin_fmus", lambda: calls.append(1) or {"X": tmp_path / "x.fmu"})
    monkeypatch.setattr(builtin, "_LAST", None)
    monkeypatch.setattr(builtin, "_SOURCES", None)
    builtin.builtin_fmus()
    builtin.builtin_fmus()
    assert len(calls) == 1
    st = os.stat(src)
    os.utime(src, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    builtin.builtin_fmus()
    assert len(calls) == 2


def test_builtin_resolution_is_saved_for_the_next_process(tmp_path, monkeypatch):
    from eecosim.fmus import builtin
    from eecosim.fmus.native import build as native_build

    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "src").mkdir()
    src = tmp_path / "src" / "physics.c"
    src.write_text("/* v1 */")
    monkeypatch.setattr(native_build, "source_files_checked",
                        lambda: sorted((tmp_path / "src").glob("*.c")))
    calls = []
    answer = {"X": tmp_path / "x.fmu"}
    monkeypatch.setattr(builtin, "_builtin_fmus", lambda: calls.append(1) or dict(answer))

    def new_process():
        monkeypatch.setattr(builtin, "_LAST", None)
        monkeypatch.setattr(builtin, "_SOURCES", None)
        return builtin.builtin_fmus()

    assert new_process() == answer and len(calls) == 1
    assert list((tmp_path / "cache" / "builtin").glob("*.json"))
    assert new_process() == answer and len(calls) == 1      # the saved answer: no check of the build
    st = os.stat(src)
    os.utime(src, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert new_process() == answer and len(calls) == 2      # a source changed: checked again
    assert new_process() == answer and len(calls) == 2
    monkeypatch.setattr(builtin, "_LAST", None)
    builtin.builtin_fmus()
    (tmp_path / "src" / "contact.c").write_text("/* new */")
    st = os.stat(tmp_path / "src")
    os.utime(tmp_path / "src", ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))   # coarse clocks
    builtin.builtin_fmus()                                  # a source added (in this process): checked again
    assert len(calls) == 3 and str(tmp_path / "src" / "contact.c") in builtin._SOURCES[1]
    monkeypatch.setattr(builtin, "_compilers", lambda: [("linux64", "another-cc", 1, 2)])
    assert new_process() == answer and len(calls) == 4      # another compiler
    monkeypatch.setenv("EECOSIM_CACHE_DIR", "off")
    new_process()
    new_process()
    assert len(calls) == 6                                  # the cache off: every process checks


def test_a_registered_builtin_name_resolves_without_reading_the_entry_points(tmp_path, monkeypatch):
    from eecosim.engine import builtins

    scans = []

    def entry_points(group):
        scans.append(group)
        return [metadata.EntryPoint("other", "builtins:dict", group)]

    monkeypatch.setattr(builtins.metadata, "entry_points", entry_points)
    reg = builtins.Registry("test.group")
    reg.register("mine", lambda: {"A": tmp_path / "a.fmu"})
    assert reg.resolve("A") == tmp_path / "a.fmu" and scans == []     # no scan of the installed packages
    with pytest.raises(builtins.SystemFileError, match=r"no built-in FMU .B. \(built-in: A\)"):   # read now
        reg.resolve("B")
    assert scans == ["test.group"] and "other" in reg.resolvers()


def test_package_versions_are_saved_for_the_next_process(tmp_path, monkeypatch):
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(results, "_VERSIONS", None)
    first = results.package_versions()
    assert list((tmp_path / "cache" / "versions").glob("*.json"))
    reads = []
    real = results.importlib_metadata.distribution
    monkeypatch.setattr(results.importlib_metadata, "distribution", lambda n: reads.append(n) or real(n))
    monkeypatch.setattr(results, "_VERSIONS", None)         # what a new process starts with
    assert results.package_versions() == first and reads == []
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))                   # another sys.path: read, not the saved ones
    monkeypatch.setattr(results, "_VERSIONS", None)
    results.package_versions()
    assert reads == list(results.PACKAGES)


def test_package_versions_are_kept_when_a_working_folder_on_sys_path_changes(tmp_path, monkeypatch):
    work = tmp_path / "work"                  # a script's or the working folder: files come and go there
    work.mkdir()
    monkeypatch.syspath_prepend(str(work))
    first = results.package_versions()
    reads = []
    real = results.importlib_metadata.distribution
    monkeypatch.setattr(results.importlib_metadata, "distribution", lambda n: reads.append(n) or real(n))
    (work / "timeseries.csv").write_text("time\n")
    st = os.stat(work)
    os.utime(work, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert results.package_versions() == first and reads == []


def test_setup_once_reads_versions_and_builtins_once_for_the_runs_of_a_study_point(tmp_path, monkeypatch):
    """Within ``setup_once()`` (a design evaluation's 29 runs) the versions and the builtin resolution are those
    the block started with, even when an install changes; after it they are read again."""
    from eecosim.engine import builtins
    from eecosim.engine.run import setup_once

    site = tmp_path / "site"
    (site / "fmpy-9.9.dist-info").mkdir(parents=True)
    (site / "fmpy-9.9.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: fmpy\nVersion: 9.9\n")
    monkeypatch.syspath_prepend(str(site))
    asked = []
    builtins.register("setup-once-test", lambda: asked.append(1) or {"setup_once_x": tmp_path / "x.fmu"})
    try:
        with setup_once():
            assert results.package_versions()["fmpy"] == "9.9"
            os.rename(site / "fmpy-9.9.dist-info", site / "fmpy-9.10.dist-info")
            (site / "fmpy-9.10.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: fmpy\n"
                                                                  "Version: 9.10\n")
            st = os.stat(site)
            os.utime(site, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
            with setup_once():   # nested: the outer block's answers
                assert results.package_versions()["fmpy"] == "9.9"
            for _ in range(3):
                assert builtins.REGISTRY.resolve("setup_once_x") == tmp_path / "x.fmu"
            assert len(asked) == 1
        assert results.package_versions()["fmpy"] == "9.10"
        builtins.REGISTRY.resolve("setup_once_x")
        assert len(asked) == 2
    finally:
        builtins.unregister("setup-once-test")
