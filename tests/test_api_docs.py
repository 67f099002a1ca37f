"""Meta-test: every public function of ``robctl``'s top level has numpydoc Parameters (and Returns) sections.

The sections are read by a small parser of numpydoc's layout (a header line
underlined by dashes; entries ``name : type`` at the section's indentation,
``a, b : type`` for several), so the test needs no extra package. The
documented parameters must be the signature's, in its order.
"""

from __future__ import annotations

import inspect
import re

import pytest

import robctl

_UNDERLINE = re.compile(r"^-{3,}$")


def sections(doc: str | None) -> dict[str, list[str]]:
    """The numpydoc sections of a docstring: header → its lines (dedented with the docstring)."""
    lines = inspect.cleandoc(doc or "").splitlines()
    found: dict[str, list[str]] = {}
    current: list[str] | None = None
    for i, line in enumerate(lines):
        if line.strip() and not line.startswith(" ") and i + 1 < len(lines) and _UNDERLINE.match(lines[i + 1]):
            current = found.setdefault(line.strip(), [])
            continue
        if _UNDERLINE.match(line) and current is not None and not current:
            continue  # the underline itself
        if current is not None:
            current.append(line)
    return found


def documented_names(section: list[str]) -> list[str]:
    """The names a Parameters section documents (entries are its unindented lines)."""
    names: list[str] = []
    for line in section:
        if not line.strip() or line.startswith((" ", "\t")):
            continue
        head = line.split(" : ", 1)[0]
        names += [name.strip().lstrip("*") for name in head.split(",") if name.strip()]
    return names


def problems(function) -> list[str]:
    """What is missing from the numpydoc of ``function`` (empty when nothing is)."""
    found = sections(function.__doc__)
    params = [name for name, p in inspect.signature(function).parameters.items() if name not in ("self", "cls")]
    wrong = []
    if params and "Parameters" not in found:
        wrong.append("no Parameters section")
    elif params and documented_names(found["Parameters"]) != params:
        wrong.append(f"Parameters document {documented_names(found['Parameters'])}, the signature has {params}")
    returns = inspect.signature(function).return_annotation
    if returns not in (None, "None", inspect.Signature.empty) and "Returns" not in found:
        wrong.append("no Returns section")
    return wrong


PUBLIC = sorted(name for name in robctl.__all__ if not name.startswith("_"))


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_function_has_numpydoc_parameters_and_returns(name):
    value = getattr(robctl, name)
    if inspect.isclass(value):
        assert inspect.getdoc(value), f"robctl.{name} has no docstring"
        return
    assert inspect.isfunction(value), f"robctl.{name} is a {type(value).__name__}, not a function"
    assert not problems(value), f"robctl.{name}: {'; '.join(problems(value))}"


def test_the_checker_finds_what_is_missing():
    def undocumented(a, b=1) -> int:
        """Summary only."""

    def half(a, b=1) -> int:
        """Summary.

        Parameters
        ----------
        a : int
            The first.
        """

    def complete(a, b, *, c=2) -> int:
        """Summary.

        Parameters
        ----------
        a, b : int
            Two at once.
        c : int
            The third,
            over two lines.

        Returns
        -------
        int
            Their sum.
        """

    def nothing_returned(a) -> None:
        """Summary.

        Parameters
        ----------
        a : int
            Ignored.
        """

    assert problems(undocumented) == ["no Parameters section", "no Returns section"]
    assert problems(half) == ["Parameters document ['a'], the signature has ['a', 'b']", "no Returns section"]
    assert problems(complete) == [] and problems(nothing_returned) == []
