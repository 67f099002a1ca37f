"""HTML building blocks of `robctl.report`: escaping, tables, embedded figures, the page.

Everything a page needs is inside it: the style sheet is inline and figures
are PNG data URIs (matplotlib, Agg), so the page opens offline, fetches
nothing and can be attached to an email.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0; color: #1d2125;
       background: #f6f7f9; line-height: 1.45; }
main { max-width: 1180px; margin: 0 auto; padding: 1.2rem 1.6rem 3rem; background: #fff; }
h1 { font-size: 1.55rem; margin: .2rem 0 .3rem; }
h2 { font-size: 1.2rem; margin: 2rem 0 .6rem; padding-bottom: .2rem; border-bottom: 2px solid #dde1e6; }
h3 { font-size: 1.02rem; margin: 1.2rem 0 .4rem; }
.meta { color: #5b6470; font-size: .9rem; margin: 0 0 .8rem; }
table { border-collapse: collapse; margin: .4rem 0 1rem; font-size: .88rem; }
div.wide { overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #d5d9de; padding: .25rem .55rem; vertical-align: top; }
th { background: #eef1f4; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.sub { color: #555; padding-left: 1.2em; }
td.vec { white-space: normal; min-width: 9em; }
td.unit { color: #5b6470; white-space: nowrap; }
td.best { background: #dcf2e3; font-weight: 600; }
td.pass { background: #dcf2e3; } td.fail { background: #fbdada; font-weight: 600; } td.info { background: #eef1f4; }
tr.section td { border-top: 2px solid #9aa3ad; }
dl.setup { display: grid; grid-template-columns: max-content 1fr; gap: .3rem 1rem; margin: .4rem 0 1rem; }
dl.setup dt { font-weight: 600; } dl.setup dd { margin: 0; }
code { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: .85em; background: #f1f3f5;
       padding: 0 .2em; border-radius: 3px; }
details { margin: .4rem 0; } summary { cursor: pointer; font-weight: 600; }
pre { background: #f6f8fa; border: 1px solid #dde1e6; padding: .6rem; overflow-x: auto; font-size: .8rem; }
figure { margin: .6rem 0 1.4rem; } figure img { max-width: 100%; height: auto; border: 1px solid #e3e6ea; }
figcaption { color: #5b6470; font-size: .85rem; }
.legend { color: #5b6470; font-size: .85rem; }
"""


@dataclass(frozen=True)
class Cell:
    """A table cell: text (escaped when rendered), CSS class, optional relative link."""

    text: str
    cls: str = ""
    href: str = ""


def esc(text: Any) -> str:
    """HTML-escaped text of ``text``."""
    return html.escape(str(text), quote=True)


def table(
    headers: Sequence[str], rows: Sequence[Sequence[Cell | str]], section_rows: Sequence[int] = (), cls: str = ""
) -> str:
    """An HTML table; ``section_rows``: indices of rows that start a new group (a heavier top border).

    The table sits in a ``div.wide`` that scrolls sideways when the table is wider than the page (the
    every-run table of a campaign with long group names), so no column is cut off at the page's edge.
    """
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = []
    for i, row in enumerate(rows):
        cells = "".join(_cell(c) for c in row)
        body.append(f'<tr class="section">{cells}</tr>' if i in section_rows and i else f"<tr>{cells}</tr>")
    cls_attr = f' class="{esc(cls)}"' if cls else ""
    return (
        f'<div class="wide"><table{cls_attr}><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody>'
        "</table></div>"
    )  # a table wider than the page scrolls on its own, never clipped


def _cell(cell: Cell | str) -> str:
    if isinstance(cell, str):
        cell = Cell(cell)
    text = esc(cell.text)
    if cell.href:
        text = f'<a href="{esc(cell.href)}">{text}</a>'
    cls = f' class="{esc(cell.cls)}"' if cell.cls else ""
    return f"<td{cls}>{text}</td>"


def definition_list(items: Sequence[tuple[str, str]]) -> str:
    """A ``<dl>`` of (term, description) pairs; descriptions are escaped, `code` spans in backticks kept."""
    return '<dl class="setup">' + "".join(f"<dt>{esc(t)}</dt><dd>{with_code(d)}</dd>" for t, d in items) + "</dl>"


def with_code(text: str) -> str:
    """Escaped text with ```code``` spans (backticks) as ``<code>``."""
    parts = esc(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def figure(fig: Any, caption: str, dpi: int = 110) -> str:
    """A matplotlib figure as an embedded PNG (data URI) with a caption; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return (
        f'<figure><img alt="{esc(caption)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{esc(caption)}</figcaption></figure>"
    )


def collapsible(summary: str, body_html: str) -> str:
    """A ``<details>`` block, closed by default."""
    return f"<details><summary>{esc(summary)}</summary>{body_html}</details>"


def preformatted(text: str) -> str:
    """Escaped preformatted text."""
    return f"<pre>{esc(text)}</pre>"


SORT_SCRIPT = """
document.querySelectorAll("table.sortable").forEach(function (t) {
  t.querySelectorAll("th").forEach(function (th, k) {
    th.title = "click to sort"; th.style.cursor = "pointer";
    th.addEventListener("click", function () {
      var body = t.tBodies[0], rows = Array.prototype.slice.call(body.rows);
      var up = th.dataset.order !== "up"; th.dataset.order = up ? "up" : "down";
      function key(r) { var s = r.cells[k] ? r.cells[k].textContent : "", x = parseFloat(s);
                        return isNaN(x) ? s : x; }
      rows.sort(function (a, b) { var x = key(a), y = key(b);
        var c = (typeof x === typeof y) ? (x < y ? -1 : x > y ? 1 : 0) : (typeof x === "number" ? -1 : 1);
        return up ? c : -c; });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""
"""The inline script (no network) that sorts a ``table.sortable`` by the column whose header is clicked."""


def page(title: str, meta: str, sections: Sequence[tuple[str, str]]) -> str:
    """The whole page: inline style, a title, a meta line, then (heading, HTML) sections.

    A page with a sortable table (``table(..., cls="sortable")``) carries
    `SORT_SCRIPT` inline: still one offline file.
    """
    body = "".join(f'<section><h2 id="{esc(_anchor(h))}">{esc(h)}</h2>{content}</section>' for h, content in sections)
    if 'class="sortable"' in body:
        body += f"<script>{SORT_SCRIPT}</script>"
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{esc(title)}</title><style>{STYLE}</style></head>"
        f'<body><main><h1>{esc(title)}</h1><p class="meta">{esc(meta)}</p>{body}</main></body></html>\n'
    )


def _anchor(heading: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in heading.lower()).strip("-")
