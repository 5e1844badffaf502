"""fmpy's ``validate_fmu`` with its check of structured variable names made cheaper, not changed.

fmpy checks each name of an FMU whose ``variableNamingConvention`` is "structured" by building a lark parser of the
naming grammar and parsing the name with it: about 2 ms a name, 4.5 CPU s for the fourteen native FMUs, whose 2,423
variables have 426 distinct names (the FMI 2.0 and 3.0 FMU of a model, and the models' shared parameters). Here the
parser of a grammar is built once and a name that parsed is remembered; a name that does not parse is parsed again
and raises again, so every problem fmpy reports is still reported, in its words. tests/test_validation_helper.py
holds the two to the same answers.
"""

from __future__ import annotations

import lark
from fmpy.validation import validate_fmu as fmpy_validate_fmu

_LARK = lark.Lark
_PARSERS: dict = {}   # (grammar, options) -> (the lark parser, {name: its parse tree})


class _RememberingLark:
    """``lark.Lark(grammar, **options)`` as fmpy's name check uses it (``.parse(name)``)."""

    def __init__(self, grammar, **options):
        key = (grammar, tuple(sorted(options.items())))
        if key not in _PARSERS:
            _PARSERS[key] = (_LARK(grammar, **options), {})
        self._parser, self._parsed = _PARSERS[key]

    def parse(self, text, *args, **kwargs):
        if args or kwargs:
            return self._parser.parse(text, *args, **kwargs)
        tree = self._parsed.get(text)
        if tree is None:
            tree = self._parsed[text] = self._parser.parse(text)
        return tree


def validate_fmu(filename, **kwargs) -> list[str]:
    """fmpy.validation.validate_fmu(filename, ...), the names' parser remembered (see the module docstring)."""
    lark.Lark = _RememberingLark
    try:
        return fmpy_validate_fmu(filename, **kwargs)
    finally:
        lark.Lark = _LARK
