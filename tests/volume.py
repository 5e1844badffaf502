"""How much the suite's randomized tests sample (issue 22): one knob for the hypothesis examples of the property
tests and the cases of the loaders' fuzzing.

``EECOSIM_TEST_VOLUME`` (default 1) scales every count given to :func:`examples`: ``0.5`` halves them, ``20``
samples twenty times as much (what ``benchmarks/properties.py`` runs). ``FUZZ_EXAMPLES``, the old name of the
fuzzing's knob (tests/faults/test_fuzz.py), is the same knob when ``EECOSIM_TEST_VOLUME`` is not set.

The default counts catch regressions of the code the tests reach; the inputs that found a bug are pinned down as
``@example`` cases (or regression tests) that run at any volume.
"""

from __future__ import annotations

import os

ENV = "EECOSIM_TEST_VOLUME"
OLD_ENV = "FUZZ_EXAMPLES"


def scale() -> float:
    """The volume factor (> 0) from the environment; 1 when unset."""
    name = ENV if os.environ.get(ENV) else OLD_ENV if os.environ.get(OLD_ENV) else None
    if name is None:
        return 1.0
    text = os.environ[name]
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise ValueError(f"environment variable {name}: expected a number > 0 (the test volume factor) but was "
                         f"{text!r}")
    return value


def examples(n: int) -> int:
    """``n`` examples (or cases) at the volume of this test run: n x :func:`scale`, rounded, at least 1."""
    return max(1, round(n * scale()))
