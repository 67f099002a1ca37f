"""Terminal safety: strings from files and specs are printed with their control characters escaped.

A label, a run-file attribute, a path or a message may hold bytes a
terminal obeys: ``ESC [ 2 J`` clears the screen, an OSC sequence sets the
window title, a carriage return overwrites the line. `escape_control`
writes every such character as a Python escape (``\\x1b``, ``\\x00``,
``\\u202e``), so it is shown, not obeyed. `SafeConsole` is a Rich console
that applies it to every string it renders (messages, table cells); `styled`
and `tagged` in `robctl.cli.common` apply it to the text they wrap.

Escaped: the C0 controls but newline and tab (a message may have several
lines), DEL, the C1 controls (U+0080-U+009F: a terminal may read U+009B as
CSI), the bidirectional overrides and isolates (U+202A-U+202E,
U+2066-U+2069: "trojan source" reordering) and lone surrogates
(U+D800-U+DFFF, which no terminal can encode).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterator
from typing import Any

from rich.console import Console
from rich.segment import Segment
from rich.text import Text

_UNSAFE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069\ud800-\udfff]")
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\ud800-\udfff]")


def _escape_one(found: re.Match[str]) -> str:
    code = ord(found.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def escape_control(text: object) -> str:
    """``text`` as a string with terminal control characters escaped (``"\\x1b[2J"`` → ``"\\\\x1b[2J"``).

    Parameters
    ----------
    text : object
        Anything; ``str(text)`` is escaped.

    Returns
    -------
    str
        Newline and tab kept; every other character of the module's list
        written as ``\\xNN`` or ``\\uNNNN``.

    Examples
    --------
    >>> escape_control("a\\x1b]0;owned\\x07b")
    'a\\\\x1b]0;owned\\\\x07b'
    """
    return _UNSAFE.sub(_escape_one, str(text))


def control_characters(text: str) -> list[str]:
    """The control characters and lone surrogates in ``text``, escaped (``['\\\\x00']``); empty if none.

    For validation: a name (a controller label) refuses these, newline and
    tab included.
    """
    return list(dict.fromkeys(_escape_one(m) for m in _CONTROL.finditer(text)))


class SafeConsole(Console):
    """A Rich console that escapes control characters in everything it prints (`escape_control`).

    Strings are escaped before layout (`render_str`: table cells and
    messages keep their width); any text segment that still holds a control
    character (a `rich.text.Text` built elsewhere) is escaped as it is
    rendered. Rich's own control segments (cursor moves) and styles are
    untouched: they never come from a file.
    """

    def render_str(self, text: str, **kwargs: Any) -> Text:
        """Rich's `Console.render_str` of the escaped ``text``."""
        return super().render_str(escape_control(text), **kwargs)

    def render(self, renderable: Any, options: Any = None) -> Iterator[Segment]:
        """Rich's `Console.render`, with control characters in text segments escaped."""
        for segment in super().render(renderable, options):
            if segment.control is None and _UNSAFE.search(segment.text):
                yield Segment(escape_control(segment.text), segment.style)
            else:
                yield segment


def safe_text(text: Any) -> Any:
    """A `rich.text.Text` with its plain text escaped (styles kept); other objects as they are."""
    if isinstance(text, Text):
        plain = text.plain
        if _UNSAFE.search(plain) is None:
            return text
        out = Text(style=text.style)
        for start, end, style in _runs(text):
            out.append(escape_control(plain[start:end]), style)
        return out
    return text


def _runs(text: Text) -> list[tuple[int, int, Any]]:
    """``(start, end, style)`` runs covering ``text`` (unstyled gaps with style None)."""
    cuts = sorted({0, len(text.plain), *(s.start for s in text.spans), *(s.end for s in text.spans)})
    runs = []
    for start, end in itertools.pairwise(cuts):
        styles = [s.style for s in text.spans if s.start <= start and s.end >= end]
        runs.append((start, end, styles[-1] if styles else None))
    return runs
