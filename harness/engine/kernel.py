"""The fixed-step loop out of Python for the common case: :func:`plan` decides whether the compiled
kernel (``native/kernel.c``, built by :mod:`eecosim.engine.native.build`) can run an execution's steps, and
:class:`Kernel` runs them.

Covered: FMI 2.0 co-simulation FMUs (:class:`eecosim.engine.slaves.FmuSlave`) whose Real and Boolean variables
the master moves and records (Integer outputs too), Gauss-Seidel or Jacobi at one step size, zero-order-hold links with their gain,
offset and negation (sampled, ``averaged`` and ``interface`` couplings are such links), the finiteness checks of
the values moved and recorded, the recorder at every point or every ``interval``, observers that need not be told
every point (progress lines: told at the end of each chunk), scenario events and any manipulator that says when
it acts (``next_tick``: called in Python before the step it acts at, where a chunk ends). The kernel calls the FMUs' fmi2 functions through the
pointers of the binaries fmpy loaded and records into a preallocated array; Python keeps the orchestration: it
runs the kernel in chunks of at most :data:`CHUNK` steps (Ctrl-C and a run's files are served between them),
hands the rows to the recorder and turns where the kernel stopped (an FMI status, a non-finite value) into the
error or warning the Python loop raises or records, through the same code.

Everything else runs in the Python loop of :mod:`eecosim.engine.algorithm` -- FMI 3.0, extrapolation,
multi-rate, adaptive stepping, retries, early return, identification, input derivatives, declared bounds,
Integer/String/Binary values, manipulators that do not say when they act (scenario events do: the kernel runs
the steps between them, ``next_tick``), strict mode, observers that want every point,
``EECOSIM_KERNEL=off`` -- and :func:`plan` says why: a fallback per reason (eecosim.engine.fallbacks,
``where = "loop"``; ``meta.json`` ``fallbacks``, run time only: not a warning). Both loops give the same bits
(tests/harness/test_kernel.py).
"""

from __future__ import annotations

import ctypes
import os
import time
from array import array

from eecosim.engine.algorithm.grid import _Discarded
from eecosim.engine.errors import Interrupted
from eecosim.engine.fallbacks import Fallback, loop_fallback
from eecosim.engine.time import TICKS_PER_SECOND, seconds

CHUNK = 2048        # steps per kernel call at most: Ctrl-C, progress and the CSV's flushes are served between calls

EK_DONE, EK_STATUS, EK_WARNING, EK_NONFINITE, EK_NONFINITE_ROW, EK_BAD_ARGS, EK_HANDBACK = range(7)
EK_OP_SET, EK_OP_STEP, EK_OP_GET, EK_OP_RECORD, EK_OP_GET_STATE, EK_OP_SET_STATE = range(6)
#: the FMI functions the kernel calls to get and set values, and its kind of each (kernel.c): FMI 2.0 Real, Boolean
#: and (read only) Integer; FMI 3.0 Float64, Boolean and (read only) the integer types up to 32 bits
_KIND = {"fmi2GetReal": 0, "fmi2SetReal": 0, "fmi2GetBoolean": 1, "fmi2SetBoolean": 1, "fmi2GetInteger": 2,
         "fmi3GetFloat64": 10, "fmi3SetFloat64": 10, "fmi3GetBoolean": 11, "fmi3SetBoolean": 11,
         "fmi3GetInt8": 12, "fmi3GetUInt8": 13, "fmi3GetInt16": 14, "fmi3GetUInt16": 15, "fmi3GetInt32": 16,
         "fmi3GetUInt32": 17}
_SET_KINDS = {"fmi2SetReal", "fmi2SetBoolean", "fmi3SetFloat64", "fmi3SetBoolean"}
#: the state functions of each FMI version (get, set, free)
_STATE_FNS = {2: ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate"),
              3: ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState")}

_p = ctypes.c_void_p
_n = ctypes.c_size_t


class _Group(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("n", _n), ("vr", ctypes.POINTER(ctypes.c_uint32)),
                ("pos", ctypes.POINTER(_n)), ("fn", _p), ("rbuf", ctypes.POINTER(ctypes.c_double)),
                ("ibuf", ctypes.POINTER(ctypes.c_int)), ("buf", _p)]


class _Link(ctypes.Structure):
    _fields_ = [("src", _n), ("src_pos", _n), ("dst_pos", _n), ("a", ctypes.c_double), ("b", ctypes.c_double),
                ("logical_not", ctypes.c_int)]


class _Slave(ctypes.Structure):
    _fields_ = [("component", _p), ("do_step", _p), ("n_out", _n), ("out", ctypes.POINTER(ctypes.c_double)),
                ("n_get", _n), ("get", ctypes.POINTER(_Group)), ("n_in", _n),
                ("in_", ctypes.POINTER(ctypes.c_double)), ("n_set", _n), ("set", ctypes.POINTER(_Group)),
                ("n_links", _n), ("links", ctypes.POINTER(_Link)), ("t_now", ctypes.POINTER(ctypes.c_double)),
                ("fmi", ctypes.c_int), ("get_state", _p), ("set_state", _p), ("state", _p),
                ("saved_out", ctypes.POINTER(ctypes.c_double)), ("saved_t", ctypes.c_double)]


class _Record(ctypes.Structure):
    _fields_ = [("slave", _n), ("n_get", _n), ("get", ctypes.POINTER(_Group)), ("n", _n),
                ("vals", ctypes.POINTER(ctypes.c_double))]


class _Run(ctypes.Structure):
    _fields_ = [("n_slaves", _n), ("slaves", ctypes.POINTER(_Slave)), ("order", ctypes.POINTER(_n)),
                ("jacobi", ctypes.c_int), ("t0", ctypes.c_int64), ("base", ctypes.c_int64),
                ("every", ctypes.c_int64), ("n_record", _n), ("record", ctypes.POINTER(_Record)), ("n_cols", _n),
                ("rows", ctypes.POINTER(ctypes.c_double)), ("rows_cap", _n), ("n_rows", _n),
                ("code", ctypes.c_int), ("op", ctypes.c_int), ("status", ctypes.c_int), ("who", _n),
                ("group", _n), ("rec", _n), ("tick", ctypes.c_int64), ("progress", ctypes.POINTER(ctypes.c_double)),
                ("step_order", ctypes.POINTER(_n)), ("snapshot", ctypes.c_int)]


def _address(fn) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value


def _why_not_algorithm(alg) -> str | None:
    if not alg.single_rate:
        return "multi-rate stepping"
    if alg.watch:
        return "adaptive stepping"
    if alg.retry:
        return "retries of discarded steps (max_retries)"
    if alg.identifiers:
        return "identification of an interface model"
    if any(alg.interp):
        return "input derivatives (canInterpolateInputs with extrapolation)"
    for i, links in enumerate(alg.links):
        for l in links:
            if l.order != 0:
                return f"extrapolation of connection {l.conn} (the kernel holds inputs, order 0)"
            if l.text:
                return f"connection {l.conn} moves text (String/Binary)"
    if any(alg.out_bounds):
        return "declared bounds to check on outputs the master moves (bounds = 'ignore' lets the kernel run)"
    return None


def _why_not_slave(s) -> str | None:
    from eecosim.engine.slaves.fmu import _FATAL_FMUS, FmuSlave

    if not isinstance(s, FmuSlave):
        return f"component {s.name!r} is not an FMI co-simulation FMU ({type(s).__name__})"
    if s.api.major not in _STATE_FNS:
        return f"component {s.name!r} is an FMI {s.api.major}.0 FMU (the kernel calls FMI 2.0 and 3.0 functions)"
    if s.strict:
        return "strict mode (a Warning must fail the run at once)"
    if s._fatal or s._errored or s._key in _FATAL_FMUS or s._strict_hit is not None:
        return f"component {s.name!r} cannot be called as usual (an earlier Error or Fatal)"
    step = f"fmi{s.api.major}DoStep"
    if step not in s._fns:
        return f"component {s.name!r} has no {step}"
    return None


def _why_no_snapshot(slaves) -> str | None:
    """With an FMI 3.0 FMU the kernel saves every FMU's state at each step's start (a step that is not plain --
    an early return, an event, a termination, a Discard -- is undone and run by the Python loop): why it cannot."""
    if not any(s.api.major == 3 for s in slaves):
        return None
    for s in slaves:
        missing = [f for f in _STATE_FNS[s.api.major][:3] if f not in s._fns]
        if not s.can_save_state or missing:
            return (f"component {s.name!r} cannot get and set its FMU state (with an FMI 3.0 FMU the kernel saves "
                    f"every state at each step's start, to hand a step with an event, an early return, a Discard "
                    f"or a termination to the Python loop)")
    return None


def plan(ex) -> tuple["Kernel | None", list[Fallback]]:
    """(a Kernel for the execution ``ex`` -- set up and initialised --, []) or (None, why the Python loop runs:
    one :class:`~eecosim.engine.fallbacks.Fallback` per reason, ``where = "loop"``, for meta.json ``fallbacks``)."""
    k, why = _plan(ex)
    return k, [loop_fallback(w) for w in dict.fromkeys(why)]    # each reason once (strict: of every slave)


def _plan(ex) -> tuple["Kernel | None", list[str]]:
    from eecosim.engine.native.build import library
    from eecosim.engine.observers import Recorder

    if os.environ.get("EECOSIM_KERNEL", "").strip().lower() in ("off", "0", "no", "false"):
        return None, ["EECOSIM_KERNEL=off"]
    alg = ex.algorithm
    why = [w for w in (_why_not_slave(s) for s in alg.slaves) if w]
    for w in (_why_not_algorithm(alg), None if why else _why_no_snapshot(alg.slaves)):
        if w:
            why.append(w)
    blind = [m for m in ex.manipulators if not callable(getattr(m, "next_tick", None))]
    if blind:
        why.append(f"manipulator {type(blind[0]).__name__} acts between steps without saying when (next_tick)")
    recorders = [o for o in ex.observers if isinstance(o, Recorder)]
    others = [o for o in ex.observers if not isinstance(o, Recorder) and getattr(o, "every_point", True)]
    if others:
        why.append(f"observer {type(others[0]).__name__} is told about every communication point")
    if len(recorders) > 1:
        why.append("more than one recorder")
    rec = recorders[0] if recorders else None
    if rec is not None and (rec._readers is None or rec._binary or rec._numeric is not None):
        why.append("the recorder records text or reads without the slaves")
    if why:
        return None, why
    lib, no = library()
    if lib is None:
        return None, [no]
    try:
        return Kernel(lib, ex, rec), []
    except _Uncovered as exc:
        return None, [str(exc)]


class _Uncovered(Exception):
    pass


class Kernel:
    """The kernel's data for one execution (buffers kept alive here); :meth:`run` steps it."""

    def __init__(self, lib, ex, recorder):
        self.lib, self.ex, self.alg, self.recorder = lib, ex, ex.algorithm, recorder
        alg = self.alg
        self._keep: list = []
        self.t_start = [s._t for s in alg.slaves]
        self.snapshot = any(s.api.major == 3 for s in alg.slaves)
        n = len(alg.slaves)
        self.slaves = (_Slave * n)()
        self.outs, self.clocks = [], []
        for i, s in enumerate(alg.slaves):
            cs = self.slaves[i]
            cs.component = s.fmu.component
            major = s.api.major
            cs.fmi = major
            cs.do_step = _address(s._fns[f"fmi{major}DoStep"])
            if self.snapshot:
                get_state, set_state, _ = _STATE_FNS[major]
                cs.get_state, cs.set_state = _address(s._fns[get_state]), _address(s._fns[set_state])
                saved = (ctypes.c_double * max(1, len(alg.out_names[i])))()
                cs.saved_out = saved
                self._keep.append(saved)
                # the kernel may set a state saved at a step's start: doStep's noSetFMUStatePriorToCurrentPoint is
                # false, in the kernel and in the steps the Python loop runs for it
                s.may_restore_state = True
            out = (ctypes.c_double * max(1, len(alg.out_names[i])))(*alg.out[i])
            self.outs.append(out)
            cs.n_out, cs.out = len(alg.out_names[i]), out
            cs.n_get, cs.get = self._groups(s, alg.out_acc[i].get_fns, get=True)
            cs.n_in = len(alg.in_names[i])
            cs.in_ = (ctypes.c_double * max(1, cs.n_in))()
            cs.n_set, cs.set = self._groups(s, alg.in_acc[i].set_fns, get=False) if cs.n_in else (0, None)
            links = (_Link * max(1, len(alg.links[i])))(*[
                _Link(l.src, l.src_pos, l.dst_pos, float(l.a), float(l.b), int(bool(l.logical_not)))
                for l in alg.links[i]])
            cs.n_links, cs.links = len(alg.links[i]), links
            clock = (ctypes.c_double * 1)(s._t)
            cs.t_now = clock
            self._keep += [cs.in_, links, clock]
            self.clocks.append(clock)
        order = (_n * n)(*alg.order)
        # Jacobi with early return steps the slaves that may return early first (the early-return pass's order)
        step_order = (_n * n)(*(alg.jacobi_order if alg.any_early else alg.order))
        self.run_ = r = _Run(n_slaves=n, slaves=self.slaves, order=order, jacobi=int(alg.algorithm == "jacobi"),
                             t0=alg.t0, base=alg.base_ticks, step_order=step_order, snapshot=int(self.snapshot))
        self._keep += [order, step_order]
        self.handed_back = 0     # steps the Python loop ran for the kernel (not plain: an event, an early return)
        # an observer's shared heartbeat (a ctypes double, ``shared_time``) gets every step's end time from the
        # compiled loop itself, so a crash inside a chunk leaves the time of the last completed step there
        beats = [o.shared_time for o in ex.observers if getattr(o, "shared_time", None) is not None]
        if len(beats) > 1:
            raise _Uncovered("more than one observer with a shared heartbeat")
        if beats:
            r.progress = ctypes.pointer(beats[0])
        self.n_cols = 0
        if recorder is not None:
            index = {name: i for i, name in enumerate(alg.names)}
            recs = (_Record * max(1, len(recorder._readers)))()
            for k, ((comp, vs), (slave, acc)) in enumerate(zip(recorder.order, recorder._readers)):
                vals = (ctypes.c_double * max(1, len(vs)))()
                ng, groups = self._groups(slave, acc.get_fns, get=True)
                recs[k] = _Record(index[comp], ng, groups, len(vs), vals)
                self._keep.append(vals)
            self.n_cols = len(recorder.columns)
            self.rows = (ctypes.c_double * (CHUNK * self.n_cols + self.n_cols))()
            r.n_record, r.record, r.n_cols, r.rows, r.rows_cap = len(recorder._readers), recs, self.n_cols, \
                self.rows, CHUNK
            r.every = 0 if recorder.every is None else recorder.every
            if recorder.t0 != alg.t0:
                raise _Uncovered("the recorder started elsewhere than the algorithm")
            self._keep.append(recs)

    def _groups(self, slave, fns, get: bool):
        """The ctypes groups of an accessor's get_fns / set_fns (Real and Boolean only)."""
        groups = (_Group * max(1, len(fns)))()
        for g, entry in enumerate(fns):
            vr_arr, pos, fname = entry[1], entry[3], entry[4]
            if fname not in _KIND or (not get and (fname not in _SET_KINDS or entry[6][1] is not None)) or (
                    get and entry[0] not in ("real", "float")):
                raise _Uncovered(f"component {slave.name!r}: {fname} (the kernel reads Real, Boolean and Integer "
                                 f"values and sets Real and Boolean ones)")
            if fname not in slave._fns:
                raise _Uncovered(f"component {slave.name!r} has no {fname}")
            kind = _KIND[fname]
            pos_arr = (_n * len(pos))(*pos)
            rbuf = (ctypes.c_double * len(pos))()
            ibuf = (ctypes.c_int * len(pos))()
            buf = (ctypes.c_double * len(pos))()     # FMI 3.0: the values of the group's type (8 bytes at most)
            groups[g] = _Group(kind, len(pos), ctypes.cast(vr_arr, ctypes.POINTER(ctypes.c_uint32)), pos_arr,
                               _address(slave._fns[fname]), rbuf, ibuf, ctypes.cast(buf, _p))
            self._keep += [vr_arr, pos_arr, rbuf, ibuf, buf]
        self._keep.append(groups)
        return len(fns), groups

    # ------------------------------------------------------------------ running
    def run(self, t0: int, h: int, n_steps: int) -> None:
        """Steps 0 .. n_steps - 1 from tick ``t0`` (the execution's loop, in chunks)."""
        ex, alg = self.ex, self.alg
        point_observers = [o for o in ex.observers if o is not self.recorder]
        k = 0
        for s, clock in zip(alg.slaves, self.clocks):
            s._clock = clock       # what the slave's log lines are stamped with while the kernel runs
        try:
            self._chunks(t0, h, n_steps, k, point_observers)
        finally:
            for s in alg.slaves:
                s._clock = None
            self._free_states()

    def _free_states(self) -> None:
        """The states the kernel saved, freed (fmiNFreeFMUState), except where the FMU may not be called."""
        from eecosim.engine.slaves.fmu import _FATAL_FMUS

        for s, cs in zip(self.alg.slaves, self.slaves):
            if not cs.state:
                continue
            state, cs.state = ctypes.c_void_p(cs.state), None
            if not (s._fatal or s._errored or s._key in _FATAL_FMUS):
                s._call("FreeFMUState", s._fns[_STATE_FNS[s.api.major][2]], s.fmu.component, ctypes.byref(state))

    def _chunk_steps(self, remaining: int, per_step: float) -> int:
        """Steps of the next kernel call: at most :data:`CHUNK`, and when the recorder writes a file, no more than
        its next flush needs (``flush_rows``) nor what takes longer than its ``flush_seconds`` at the wall time per
        step of the last call: a crash inside the compiled loop loses no more than the recorder's chunk."""
        m = min(CHUNK, remaining)
        rec = self.recorder
        if rec is not None and getattr(rec, "_writer", None) is not None:
            m = min(m, max(1, rec.flush_rows - rec._pending))
            if per_step > 0:
                m = min(m, max(1, int(rec.flush_seconds / per_step)))
        return m

    def _manipulate(self, t0: int, h: int, k: int, m: int) -> int:
        """Before step ``k``: the manipulators' ``step_commencing`` (as the Python loop calls it before that step);
        returns ``m`` cut to end before the next step one of them acts before (their ``next_tick``)."""
        ex = self.ex
        if not ex.manipulators:
            return m
        t = t0 + k * h
        ex.tick = t
        for man in ex.manipulators:
            man.step_commencing(ex, t)
        for man in ex.manipulators:
            nt = man.next_tick()
            if nt is not None:
                # the first step n whose start t0 + n h is at or after nt, and after k (the events up to t played)
                m = min(m, max(1, -((t0 - nt) // h) - k))
        return m

    def _chunks(self, t0, h, n_steps, k, point_observers):
        ex, r = self.ex, self.run_
        per_step = 0.0
        while k < n_steps:
            m = self._manipulate(t0, h, k, self._chunk_steps(n_steps - k, per_step))
            w0 = time.perf_counter()
            done = self.lib.ek_run_steps(ctypes.byref(r), k, m)
            if done > 0:
                per_step = (time.perf_counter() - w0) / done
            if done < 0:
                raise RuntimeError(f"the compiled kernel refused its arguments (code {r.code})")
            self._sync(t0, h, k, done)
            if self.recorder is not None and r.n_rows:
                self.recorder.add_block(self._rows(r.n_rows), r.n_rows)
            k += done
            ex.steps_done += done
            if done:
                ex.tick = t0 + k * h
                for o in point_observers:
                    o.step_complete(ex, ex.tick)
            if r.code == EK_HANDBACK:
                self._python_step(t0, h, k)
                k += 1
            elif r.code != EK_DONE:
                self._stopped(t0, h, k)
            if ex._interrupt:
                raise Interrupted(f"interrupted (SIGINT) after the step to t = {seconds(t0 + k * h):.9g} s; results "
                                  f"up to there were kept")

    def _python_step(self, t0: int, h: int, k: int) -> None:
        """Step ``k``, which the kernel undid (not plain: an early return, an event, a termination or a Discard),
        run by the Python loop as it runs every step -- the manipulators told, the algorithm's step, the observers
        told at each point it reaches --, then the kernel's values made the algorithm's again."""
        ex, alg = self.ex, self.alg
        t = t0 + k * h
        ex.tick = t
        self.handed_back += 1
        for man in ex.manipulators:
            man.step_commencing(ex, t)
        alg.do_step(t, h)          # observers (the recorder too) are told at each accepted point (ex._point_reached)
        ex.steps_done += 1
        for i, s in enumerate(alg.slaves):
            out = self.outs[i]
            for j, v in enumerate(alg.out[i]):
                out[j] = v
            self.clocks[i][0] = s._t

    def _rows(self, n: int) -> array:
        """The first ``n`` rows of the buffer, copied as they are (a flat array of doubles, row after row)."""
        out = array("d")
        out.frombytes(memoryview(self.rows).cast("B")[:n * self.n_cols * 8])
        return out

    def _sync(self, t0: int, h: int, k: int, done: int) -> None:
        """The algorithm's values and the slaves' times as the Python loop leaves them after step k + done - 1."""
        alg = self.alg
        for i in range(len(alg.slaves)):
            alg.out[i] = self.outs[i][:len(alg.out_names[i])]
        if done:
            end = t0 + (k + done) * h
            alg.out_t = [end] * len(alg.slaves)
            ts, hs = (end - h) / TICKS_PER_SECOND, h / TICKS_PER_SECOND
            for s in alg.slaves:
                s._t = ts + hs

    def _stopped(self, t0: int, h: int, k: int) -> None:
        """Act on why the kernel stopped in step ``k`` (or, for a Warning, after it) as the Python loop would."""
        alg, r = self.alg, self.run_
        i = r.who
        s = alg.slaves[i] if r.code in (EK_STATUS, EK_WARNING, EK_NONFINITE) else None
        if r.code == EK_NONFINITE:
            alg._checked(i, self.outs[i][:len(alg.out_names[i])], r.tick)   # raises NonFiniteValue
            raise RuntimeError("the kernel saw a non-finite value the check did not")  # pragma: no cover
        if r.code == EK_NONFINITE_ROW:
            flat = self.rows[r.n_rows * self.n_cols:(r.n_rows + 1) * self.n_cols]
            self.recorder._take(self.ex, flat)                                  # raises NonFiniteValue
            raise RuntimeError("the kernel saw a non-finite row the check did not")  # pragma: no cover
        t = r.tick
        if r.op == EK_OP_STEP:
            ts, hs = t / TICKS_PER_SECOND, h / TICKS_PER_SECOND
            ok = s._status(r.status, f"fmi{s.api.major}DoStep", time=ts, step=hs, discard_ok=True)
            if r.code == EK_WARNING:
                return
            s.discard = s.early = None
            try:
                alg._stepped(i, t, h, ts, s.step_outcome(*s.api.step_result(s, ok, ts, hs), ts, hs))
            except _Discarded as d:
                raise alg._discard_error(d, alg._why_not_redone()) from None
            raise RuntimeError("a Discard the algorithm did not act on")  # pragma: no cover
        if r.op in (EK_OP_GET_STATE, EK_OP_SET_STATE):
            fname = _STATE_FNS[s.api.major][r.op - EK_OP_GET_STATE]
            s._status(r.status, fname.replace("FMUstate", "FMUState"), time=self.clocks[i][0])
            return
        if r.op == EK_OP_SET:
            fns = alg.in_acc[i].set_fns
            names = alg.in_names[i]
            # the slave's time before its step: where the Python loop's previous step left it
            when = self.t_start[i] if t == t0 else (t - h) / TICKS_PER_SECOND + h / TICKS_PER_SECOND
        elif r.op == EK_OP_GET:
            fns, names = alg.out_acc[i].get_fns, alg.out_names[i]
            when = (t - h) / TICKS_PER_SECOND + h / TICKS_PER_SECOND
        else:
            slave, acc = self.recorder._readers[r.rec]
            fns, names = acc.get_fns, acc.names
            when = (t - h) / TICKS_PER_SECOND + h / TICKS_PER_SECOND
        pos, fname = fns[r.group][3], fns[r.group][4]
        variable = names[pos[0]] if len(pos) == 1 and r.op == EK_OP_SET else None
        s._status(r.status, fname, variable=variable, time=when)   # raises, or records a Warning
