"""CF conventions of the run file: which ``units`` UDUNITS reads, and where free text goes.

CF-1.10 asks every ``units`` attribute to be a unit UDUNITS-2 parses. Most
robctl units are (``rad``, ``N*m*s/rad``, ``A/(N*m)``); some controller
signals' are prose ("s/rad per N*m": UDUNITS would even read "per" as a
division and get another unit; "‖Yᵀσ‖ (mixed units)"). `cf_unit_attrs`
keeps a parseable unit as ``units`` and moves any other text to
``long_name`` (``"<signal> [<text>]"``) and ``robctl_units``, so CF tools
see no wrong unit and robctl still reads the text back (`robctl.runlog`).
A plugin controller's declared units get the same check when its run file
is written, with a warning naming the signal (`robctl.runner`). No UDUNITS
library is needed: `udunits_parseable` accepts a conservative subset of its
grammar (the tests check the subset against the ``udunits2`` program where
it is installed).
"""

from __future__ import annotations

import re

UNITS_TEXT_ATTR = "robctl_units"
"""Attribute holding a unit UDUNITS cannot parse (free text), which is then no ``units``."""

#: Unit symbols robctl's UDUNITS check accepts (SI, with the SI prefixes below), and dimensionless ``1``.
_UDUNITS_SYMBOLS = {
    "s",
    "m",
    "g",
    "kg",
    "N",
    "A",
    "V",
    "W",
    "J",
    "Hz",
    "rad",
    "sr",
    "ohm",
    "H",
    "F",
    "C",
    "K",
    "Pa",
    "T",
    "Wb",
    "S",
    "min",
    "h",
    "degree",
    "percent",
    "count",
}
_PREFIXES = ("", "m", "u", "n", "k", "M", "G", "c", "d", "p", "µ")
_UNIT_TOKEN = re.compile(r"\s*(?:([A-Za-zµ]+)|([0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?)|(\*\*|[*./^()\-]))")


def udunits_parseable(unit: str) -> bool:
    """Whether ``unit`` is a unit UDUNITS-2 parses (products, quotients, integer powers of SI symbols).

    A conservative subset of the UDUNITS grammar: symbols of
    ``_UDUNITS_SYMBOLS`` with an SI prefix, numbers, ``*``, ``.``, spaces,
    ``/``, ``^`` or ``**`` with an integer exponent, parentheses. Anything
    else (``‖e‖``, "per", commas, words) is free text: the run file then
    moves it to ``long_name`` (`cf_unit_attrs`).
    """
    text, pos, depth, expect_operand = unit.strip(), 0, 0, True
    if not text:
        return False
    while pos < len(text):
        match = _UNIT_TOKEN.match(text, pos)
        if not match or match.end() == pos:
            return False
        pos = match.end()
        word, number, op = match.groups()
        if word is not None:
            if not any(word.startswith(p) and word[len(p) :] in _UDUNITS_SYMBOLS for p in _PREFIXES):
                return False
            expect_operand = False
        elif number is not None:
            expect_operand = False
        elif op == "(":
            depth += 1
            expect_operand = True
        elif op == ")":
            depth -= 1
            if depth < 0 or expect_operand:
                return False
        elif op == "-":
            if not expect_operand:  # a sign, only before a number (an exponent)
                return False
        else:  # * . / ^ **
            if expect_operand:
                return False
            expect_operand = True
    return depth == 0 and not expect_operand


def cf_unit_attrs(name: str, unit: str) -> dict[str, str]:
    """The unit attributes of series ``name``: ``units``, or (free text) ``long_name`` and `UNITS_TEXT_ATTR`."""
    if unit in ("", "1") or udunits_parseable(unit):
        return {"units": unit}
    return {"long_name": f"{name.rsplit('/', 1)[-1]} [{unit}]", UNITS_TEXT_ATTR: unit}
