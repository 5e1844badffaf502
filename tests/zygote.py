"""Commands run as a user runs them, without paying the interpreter's imports each time: children forked from one
pre-imported interpreter (a "zygote").

``python -c CODE ARGS`` and ``python -m MODULE ARGS`` cost 1-2 CPU s of imports each (numpy, scipy, pandas,
matplotlib, eecosim) before the command does anything; the docs examples and the CLI tests run dozens. A
:class:`Zygote` is a ``python -c`` process started with the environment the commands get, which imports those
modules, checks it is still single-threaded (Python threads: a fork copies only the forking one), and then forks a
child per command. The child becomes what the fresh interpreter would have been before its first statement:

* the environment, the working folder, ``sys.argv`` (``['-c', ...]`` or the module's path) and ``sys.path[0]``
  (``''`` for ``-c``, the working folder for ``-m``) are the request's; stdin is /dev/null, stdout and stderr are
  files (what ``capture_output`` gives: not a terminal);
* ``tempfile.tempdir`` is reset, so the request's ``TMPDIR`` counts; ``__main__`` holds only the interpreter's own
  dunder names; a module run with ``-m`` is not imported yet (taken out of ``sys.modules`` where preloaded); the
  code or module then runs as ``__main__`` and the interpreter exits as it would (exit handlers, flushing,
  ``os._exit`` where the command uses it); the exit status is the child's.

What a fresh interpreter would do differently: modules read the environment when they are first imported. So a
zygote serves only requests whose environment is exactly the one it was started with (:meth:`Zygote.run` refuses
any other), except the variables listed in :data:`LATE` that are read when used, not at import (``TMPDIR`` & co.:
tempfile reads them at its first ``gettempdir()`` -- the zygote refuses to start if an import made that call --
and pytest's ``PYTEST_CURRENT_TEST``). Nothing of a child's run reaches the zygote or the next child (each is a
fork of the same pre-imported, never-run state).

CPU accounting: the children's CPU time counts for the zygote, and the zygote's for its parent when it exits
(getrusage's children); :attr:`Completed.cpu` is each child's own.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

# read when used, never at import by the preloaded modules: the temporary folder (tempfile.gettempdir(), reset in
# the child) and pytest's name of the test phase (set for each phase; the commands do not read it)
LATE = frozenset({"TMPDIR", "TEMP", "TMP", "PYTEST_CURRENT_TEST"})

# the modules the commands import; the child imports anything else itself, as a fresh interpreter would
PRELOAD = ("numpy", "scipy.integrate", "scipy.optimize", "pandas", "matplotlib", "matplotlib.pyplot", "eecosim.cli",
           "eecosim.api", "eecosim.paper.collision", "eecosim.models.reference", "eecosim.engine.run")

_SERVER = r'''
import sys
def _serve(preload):
    import io, json, os, sys, threading
    for m in preload:
        __import__(m)
    if threading.active_count() != 1:
        raise SystemExit(f"zygote: {threading.active_count()} threads after the imports: cannot fork safely")
    if sys.modules.get("tempfile") is not None and sys.modules["tempfile"].tempdir is not None:
        raise SystemExit("zygote: an import asked for the temporary folder: a child would not see its own TMPDIR")
    ctl_in, ctl_out = sys.stdin.buffer, sys.stdout
    ctl_out.write("ready\n")
    ctl_out.flush()
    while True:
        line = ctl_in.readline()
        if not line:
            os._exit(0)
        req = json.loads(line)
        pid = os.fork()
        if pid:
            ctl_out.write(f"{pid}\n")
            ctl_out.flush()
            _, status, use = os.wait4(pid, 0)
            ctl_out.write(json.dumps({"returncode": os.waitstatus_to_exitcode(status),
                                      "cpu": use.ru_utime + use.ru_stime}) + "\n")
            ctl_out.flush()
            continue
        # the child: the fresh interpreter the request describes
        null = os.open(os.devnull, os.O_RDONLY)
        out = os.open(req["stdout"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        err = os.open(req["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        for fd, to in ((null, 0), (out, 1), (err, 2)):
            os.dup2(fd, to)
            os.close(fd)
        sys.stdin = sys.__stdin__ = io.TextIOWrapper(io.BufferedReader(io.FileIO(0, "r", closefd=False)))
        os.environ.clear()
        os.environ.update(req["env"])
        os.chdir(req["cwd"])
        import tempfile
        tempfile.tempdir = None
        main = sys.modules["__main__"]
        for k in [k for k in vars(main) if not (k.startswith("__") and k.endswith("__"))]:
            delattr(main, k)
        if req["module"] is None:
            sys.argv = ["-c", *req["args"]]
            sys.path[0] = ""
            return compile(req["code"], "<string>", "exec")
        sys.argv = ["-m", *req["args"]]
        sys.path[0] = os.getcwd()
        # not imported yet, as in a fresh interpreter (runpy would warn of a module found in sys.modules)
        mod = req["module"]
        if sys.modules.pop(mod, None) is not None and "." in mod:
            parent, _, leaf = mod.rpartition(".")
            if hasattr(sys.modules.get(parent), leaf):
                delattr(sys.modules[parent], leaf)
        return compile(f"__import__('runpy')._run_module_as_main({req['module']!r})", "<string>", "exec")
exec(_serve(sys.argv[1:]))
'''


@dataclass
class Completed:
    """What :func:`subprocess.run` with ``capture_output=True, text=True`` gives, and the child's CPU seconds."""
    args: list[str]
    returncode: int
    stdout: str
    stderr: str
    cpu: float = 0.0


class Zygote:
    """One pre-imported ``python -c`` process started with ``env``; :meth:`run` forks a child per command."""

    def __init__(self, env: dict[str, str], scratch: Path, preload=PRELOAD):
        self.env = dict(env)
        self.scratch = Path(scratch)
        self.scratch.mkdir(parents=True, exist_ok=True)
        self.n = 0
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER, *preload], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=open(self.scratch / "zygote.err", "w"),
                                     env=self.env, cwd=self.scratch, text=True)
        ready = self._read(300)
        if ready != "ready":
            self.close()
            raise RuntimeError(f"the zygote did not start: {(self.scratch / 'zygote.err').read_text()[-2000:]}")

    def _read(self, timeout: float | None = None) -> str:
        if timeout is not None and not select.select([self.proc.stdout], [], [], timeout)[0]:
            return ""
        return self.proc.stdout.readline().strip()

    def serves(self, env: dict[str, str]) -> bool:
        """Whether a command with ``env`` sees what a fresh interpreter would: the same environment but for
        :data:`LATE`."""
        keys = (set(env) | set(self.env)) - LATE
        return all(env.get(k) == self.env.get(k) for k in keys)

    def run(self, args: list[str], *, cwd, env: dict[str, str] | None = None, code: str | None = None,
            module: str | None = None, timeout: float = 900) -> Completed:
        """``python -c code *args`` or ``python -m module *args`` in ``cwd`` with ``env`` (default: the zygote's)."""
        env = self.env if env is None else env
        if not self.serves(env):
            diff = sorted(k for k in (set(env) | set(self.env)) - LATE if env.get(k) != self.env.get(k))
            raise ValueError(f"the zygote was started with another environment ({', '.join(diff)} differ)")
        if (code is None) == (module is None):
            raise ValueError("give code or module")
        self.n += 1
        out, err = self.scratch / f"{self.n}.out", self.scratch / f"{self.n}.err"
        self.proc.stdin.write(json.dumps({"args": list(args), "cwd": str(cwd), "env": dict(env), "code": code,
                                          "module": module, "stdout": str(out), "stderr": str(err)}) + "\n")
        self.proc.stdin.flush()
        pid = self._read()
        if not pid:
            raise RuntimeError(f"the zygote died: {(self.scratch / 'zygote.err').read_text()[-2000:]}")
        reply = self._read(timeout)
        if not reply:   # as subprocess.run(timeout=...): the child killed, TimeoutExpired
            os.kill(int(pid), signal.SIGKILL)
            self._read()
            raise subprocess.TimeoutExpired(list(args), timeout)
        reply = json.loads(reply)
        text = Completed(list(args), reply["returncode"], out.read_text(errors="replace"),
                         err.read_text(errors="replace"), reply["cpu"])
        out.unlink()
        err.unlink()
        return text

    def close(self):
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
