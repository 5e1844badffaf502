"""No silent downgrade: what the system file asks for and the run does not do.

When the master cannot run a coupling or an option as the system file (or a default it did not change) asks --
``coupling = "interface"`` it cannot wire or identify, early return it cannot continue from, retries without
state save/restore, an extrapolation, derivative, average or identify option that does not apply to its
connection -- it records a :class:`Fallback`: where (the connection or the option), what was asked, what is used
instead, why, and what it costs where that is known (the measured error class of the coupling it falls back to at
that step; the caller's :meth:`eecosim.engine.run.RunHooks.fallback_cost` knows it, the engine does not).

:func:`eecosim.engine.run.run_system` prints each on stderr (``eecosim: warning: ...``) before the first step,
records them in ``meta.json`` (``fallbacks``, and as warnings: the run is ``complete_with_warnings``), and under
``strict`` (``[system] strict = true`` or ``--strict``) the run is refused before any FMU is initialised
(:class:`FallbackRefused`, a configuration error: exit code 2).

One kind of fallback costs run time only: the steps run in the Python loop where the compiled kernel
(:mod:`eecosim.engine.kernel`) does not cover the run (``where = "loop"``, :func:`loop_fallback`). Both loops give
the same bits, so it is recorded in ``meta.json`` ``fallbacks`` with its reason like every other, but it is not a
warning (``warning = False``: not printed, not counted, the run stays ``complete``) and ``strict`` does not refuse it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from eecosim.engine.errors import FallbackRefused


@dataclass
class Fallback:
    where: str                  # "connection ee.F_robot -> robot.F_robot", "early_return", "max_retries"
    asked: str                  # "coupling = 'interface'"
    used: str                   # "coupling = 'averaged'"
    reason: str                 # why the master cannot do what is asked
    coupling: str | None = None     # the coupling it falls back to (whose measured cost the caller may know)
    step: float | None = None       # s, the step the fallback coupling runs at
    cost: str | None = None         # what it costs, where known (filled in by run_system from its hooks)
    warning: bool = True            # False: run time only, the same results (the Python loop for the kernel)

    def message(self) -> str:
        cost = f"; cost: {self.cost}" if self.cost else ""
        return f"{self.where}: {self.asked} is not used, {self.used} instead: {self.reason}{cost}"

    def as_dict(self) -> dict:
        return {**asdict(self), "message": self.message()}


LOOP = "loop"    # the ``where`` of the Python loop run for the compiled kernel


def loop_fallback(reason: str) -> Fallback:
    """The steps run in the Python loop, not the compiled kernel, because of ``reason`` (run time only)."""
    return Fallback(LOOP, "the compiled fixed-step loop (eecosim.engine.kernel)", "the Python loop", reason,
                    cost="run time only: both loops give the same bits (tests/harness/test_kernel.py)", warning=False)


def refuse(fallbacks: list[Fallback], where: str = "") -> None:
    """Raise :class:`FallbackRefused` listing ``fallbacks`` that change results (nothing when there are none)."""
    fallbacks = [f for f in fallbacks if f.warning]
    if not fallbacks:
        return
    problems = [f.message() for f in fallbacks]
    raise FallbackRefused(f"{where}strict: the run would not do what the system file asks "
                          f"({len(problems)} fallback{'s' if len(problems) > 1 else ''}; fix them or turn strict off)",
                          problems if len(problems) > 1 else [problems[0]])
