"""Shared fixtures: reference runs of the paper's scenarios are computed once per test session.

The suite leaves nothing in the temporary folder: the session runs with its own (``TMPDIR`` and
``tempfile.tempdir``, inherited by subprocesses; pytest's ``tmp_path`` stays in the real one), each test's new
entries there are noted, and the session fails naming every entry still there at its end with the test that made
it (:class:`TempGuard`). Other processes sharing /tmp cannot trip it.

The suite runs ``builtin:Robot`` & co. as the pythonfmu FMUs (the design card's FMUs, whose FMI behaviour many
tests pin down); tests/native/ and tests/fmus/test_builtin_kinds.py run the native ones by name or with
``EECOSIM_FMUS=native``; the docs examples and the vendor-robot identification run what a user gets (native where a
C compiler is found: :func:`user_fmus`). Subprocesses inherit the setting.
"""

import os
import shutil
import sys
import tempfile

import pytest

os.environ.setdefault("EECOSIM_FMUS", "pythonfmu")

# Bytecode as Python writes it by default (__pycache__ beside the sources, ignored by git), even where the
# environment says not to (PYTHONDONTWRITEBYTECODE, set on some CI images): the suite starts a few hundred Python
# processes (the commands, sweep and Dask workers, FMU builds) and rewrites every test module in each xdist worker,
# and without it each of them compiles from source every module it imports (about 30 CPU s of a run).
if os.environ.pop("PYTHONDONTWRITEBYTECODE", None) is not None:
    sys.dont_write_bytecode = False

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _check_install() -> None:
    """The suite tests this checkout: ``eecosim`` must be its harness/ folder (an editable install of another
    checkout would be tested silently otherwise)."""
    if not os.path.isdir(os.path.join(ROOT, "harness")):   # a copy of this file in a test's own project
        return
    import eecosim

    where = os.path.dirname(os.path.abspath(eecosim.__file__))
    if where != os.path.join(ROOT, "harness"):
        raise RuntimeError(f"eecosim is imported from {where}, not from this checkout {ROOT}: install it with "
                           f"python -m pip install -e {ROOT!r}")


_check_install()


# process-lifetime folders removed at interpreter exit (atexit), after the session ends: (module, attribute)
AT_EXIT = [("eecosim.engine.formats.ssp.common", "_PRIVATE_ROOT"), ("eecosim.engine.native.build", "_PRIVATE_ROOT")]


class TempGuard:
    """A private temporary folder for the session; which test left what in it."""

    def __init__(self):
        self.real = tempfile.gettempdir()
        self.saved = {k: os.environ.get(k) for k in ("TMPDIR", "TEMP", "TMP", "DASK_TEMPORARY_DIRECTORY",
                                                     "EECOSIM_CACHE_DIR")}
        self.root = tempfile.mkdtemp(prefix="eecosim-tests-")
        # Dask keeps a dask-scratch-space folder in its temporary directory for good (a worker restarted after a
        # crash or a Fatal makes it again wherever a test's LocalCluster pointed the first): the session's own,
        # outside the checked folder, removed with it
        self.dask = tempfile.mkdtemp(prefix="eecosim-tests-dask-")
        # eecosim's caches (unpacked FMUs, compiled objects, package versions): this test run's own, not the user's;
        # one for all xdist workers (the caches are made for processes sharing them), in pytest's base folder of
        # the run, which pytest removes with its old runs
        self.cache = tempfile.mkdtemp(prefix="eecosim-tests-cache-")
        self.shared_cache = None
        self.made: dict[str, str] = {}   # entry -> node id of the test that made it

    def install(self):
        for k in self.saved:
            os.environ[k] = self.root
        os.environ["DASK_TEMPORARY_DIRECTORY"] = self.dask
        os.environ["EECOSIM_CACHE_DIR"] = self.cache
        tempfile.tempdir = self.root

    def entries(self) -> set[str]:
        try:
            return set(os.listdir(self.root))
        except OSError:
            return set()

    def restore(self) -> list[str]:
        """Back to the real temporary folder; the entries left, as 'name (made by test)' lines; the folder removed.
        The folders this process removes at its exit (:data:`AT_EXIT`) do not count."""
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        tempfile.tempdir = None
        at_exit = set()
        for module, name in AT_EXIT:
            folder = getattr(sys.modules.get(module), name, None)
            if folder is not None:
                at_exit.add(os.path.basename(str(folder)))
        left = sorted(self.entries() - at_exit)
        shutil.rmtree(self.root, ignore_errors=True)
        shutil.rmtree(self.dask, ignore_errors=True)
        if self.shared_cache is None:   # a shared one may still be in use by another worker
            shutil.rmtree(self.cache, ignore_errors=True)
        return [f"{n} (made by {self.made.get(n, 'a session fixture or the collection')})" for n in left]


_GUARD: TempGuard | None = None


#: the workers of ``-n auto`` beyond one per core. Many tests wait on other processes (the commands, FMU builds,
#: sweep and Dask workers, timeouts) while their worker's core could run another test, and beside another CPU-bound
#: process the cores are shared among the runnable processes, so more workers get more of them. Measured on fresh
#: clones, 2 cores (tests/README.md): 2 workers 232 s idle, 335 s with a CPU-bound process beside; 4 workers
#: 248 s and 279 s.
EXTRA_WORKERS = 2


def pytest_xdist_auto_num_workers(config):
    """``-n auto`` (and ``logical``): the usable cores + :data:`EXTRA_WORKERS`; ``PYTEST_XDIST_AUTO_NUM_WORKERS``
    still sets the count (pytest-xdist's own rule answers then)."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return cores + EXTRA_WORKERS


@pytest.hookimpl(trylast=True)
def pytest_configure(config):
    global _GUARD
    factory = getattr(config, "_tmp_path_factory", None)
    if factory is not None:
        factory.getbasetemp()    # pytest's tmp_path folders stay where pytest keeps them (and keeps the last 3)
    # multiprocessing's own folder of the process (the forkserver's socket; removed at exit, after the session's
    # temporary folder): made now, in the real temporary folder
    import multiprocessing.util

    multiprocessing.util.get_temp_dir()
    _GUARD = TempGuard()
    if factory is not None and os.environ.get("PYTEST_XDIST_WORKER"):
        shared = factory.getbasetemp().parent / "shared-cache"   # pytest-N/popen-gwK -> pytest-N (run_shared_dir)
        shared.mkdir(exist_ok=True)
        os.rmdir(_GUARD.cache)
        _GUARD.shared_cache = _GUARD.cache = str(shared)
    _GUARD.install()


@pytest.fixture(autouse=True)
def _temp_entries():
    before = _GUARD.entries() if _GUARD else set()
    yield
    if _GUARD:
        for n in _GUARD.entries() - before:
            _GUARD.made.setdefault(n, os.environ.get("PYTEST_CURRENT_TEST", "?").rsplit(" (", 1)[0])


_WORKERS_LEFT: list[str] = []   # on the xdist controller: what the workers' tests left


def pytest_testnodedown(node, error):
    """xdist controller: a worker's leftovers (its exit status does not reach the run's)."""
    _WORKERS_LEFT.extend(getattr(node, "workeroutput", {}).get("eecosim_temp_left", []))


def pytest_sessionfinish(session, exitstatus):
    global _GUARD
    if _GUARD is None:
        return
    left, _GUARD = _GUARD.restore() + _WORKERS_LEFT, None
    if hasattr(session.config, "workeroutput"):   # an xdist worker: the controller reports it
        session.config.workeroutput["eecosim_temp_left"] = left
        return
    if left:
        tr = session.config.pluginmanager.get_plugin("terminalreporter")
        msg = "the tests left in the temporary folder: " + "; ".join(left)
        if tr is not None:
            tr.ensure_newline()
            tr.write_line(msg, red=True)
        else:
            print(msg)
        if session.exitstatus == 0:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED


_ONCE: dict[str, object] = {}


def once_per_run(key: str, compute):
    """``compute()`` once per test run, by whichever process asks first: the other xdist workers load its pickle
    from the run's shared cache folder (waiting for it under a file lock, not a timer); memoised in the process.
    ``key`` names everything the result depends on; for deterministic computations only (the result is what the
    other processes would have computed, bit for bit)."""
    if key in _ONCE:
        return _ONCE[key]
    import fcntl
    import hashlib
    import pickle

    folder = os.path.join(_GUARD.cache if _GUARD else tempfile.gettempdir(), "once-per-run")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, hashlib.sha256(key.encode()).hexdigest()[:32])
    with open(path + ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            with open(path + ".pickle", "rb") as f:
                value = pickle.load(f)
        except FileNotFoundError:
            value = compute()
            with open(path + ".part", "wb") as f:
                pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(path + ".part", path + ".pickle")
    _ONCE[key] = value
    return value


def _reference(name: str, **overrides):
    from eecosim.models.scenarios import scenario

    sc = scenario(name, **overrides)
    # keyed by what the solver is given (a region spelt by its parameters or by its name is one solution)
    key = repr((sc.configuration, sorted(sc.params.as_dict().items()), sc.stop_time, sc.controller))
    return once_per_run(f"reference {key}", lambda: _solve_reference(name, overrides))


def _solve_reference(name: str, overrides: dict):
    from eecosim.paper.metrics import compute_metrics
    from eecosim.models.reference import run_scenario
    from eecosim.models.scenarios import scenario

    sc = scenario(name, **overrides)
    res = run_scenario(sc)
    df = res.to_pandas()
    return sc, res, df, compute_metrics(df, C2=sc.params.C2)


@pytest.fixture(scope="session")
def once():
    """once(key, compute) -> :func:`once_per_run`: a deterministic result computed once per test run."""
    return once_per_run


@pytest.fixture(scope="session")
def reference():
    """reference(name, **overrides) -> (scenario, ReferenceResult, DataFrame, metrics) of the reference solver's
    run of ``scenario(name, **overrides)``, solved once per test run (:func:`once_per_run`)."""
    return _reference


@pytest.fixture(scope="module")
def zygote(tmp_path_factory):
    """zygote(env=None) -> a :class:`tests.zygote.Zygote` started with ``env`` (default: this process's
    environment), one per environment for the module: a command run through it is a child forked from a
    pre-imported interpreter, what ``python -c`` / ``python -m`` gives without its imports. Module-scoped so
    that the CPU time of the zygote and its children (counted for this process when the zygote exits, at the
    module's last test) stays with the module's tests in benchmarks/suite_cost.py."""
    from tests.zygote import Zygote

    made = []

    def get(env=None):
        env = dict(os.environ) if env is None else env
        for z in made:
            if z.serves(env):
                return z
        made.append(Zygote(env, tmp_path_factory.mktemp("zygote")))
        return made[-1]

    yield get
    for z in made:
        z.close()


@pytest.fixture(scope="session")
def run_shared_dir(tmp_path_factory):
    """shared(name) -> a folder every process of this test run uses (the xdist workers' common base folder, else
    the session's own): for builds that lock and reuse what is fresh (native and pythonfmu FMUs), so each is built
    once per run, not once per worker."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent          # pytest-N/popen-gwK -> pytest-N, shared by the workers of this run

    def shared(name: str):
        d = base / f"shared-{name}"
        d.mkdir(exist_ok=True)
        return d

    return shared


@pytest.fixture
def user_fmus(monkeypatch):
    """In this test (and the commands it starts) ``builtin:`` names what a user gets: the native FMUs where they can
    be built here, else the pythonfmu ones; returns the kind."""
    from eecosim.fmus.builtin import native_available

    kind = "native" if native_available() is None else "pythonfmu"
    monkeypatch.setenv("EECOSIM_FMUS", kind)
    return kind
